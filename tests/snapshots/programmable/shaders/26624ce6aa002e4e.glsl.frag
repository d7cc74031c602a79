#version 330 core
#line 3 0
layout(location = 0) out vec4 fx_frag_color;
#line 45 1

precision mediump float;
uniform sampler2D u_tex;
uniform lowp vec4 u_tint;
uniform float u_time;
in vec2 v_uv;
void main()
{
    vec4 c = texture(u_tex, v_uv + vec2(u_time * 0.01, 0.0));
    fx_frag_color = c * u_tint;
}
