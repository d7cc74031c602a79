#version 100
#line 57 1

precision mediump float;
uniform lowp vec4 u_tint;
void main()
{
    gl_FragColor = u_tint;
}
