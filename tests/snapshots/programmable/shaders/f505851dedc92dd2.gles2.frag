#version 100
#line 45 1

precision mediump float;
uniform sampler2D u_tex;
uniform lowp vec4 u_tint;
uniform float u_time;
varying vec2 v_uv;
void main()
{
    vec4 c = texture2D(u_tex, v_uv + vec2(u_time * 0.01, 0.0));
    gl_FragColor = c * u_tint;
}
