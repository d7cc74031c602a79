#version 330 core
#line 3 0
layout(location = 0) out vec4 fx_frag_color;
#line 57 1

precision mediump float;
uniform lowp vec4 u_tint;
void main()
{
    fx_frag_color = u_tint;
}
