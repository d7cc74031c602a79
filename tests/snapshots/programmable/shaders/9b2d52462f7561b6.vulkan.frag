#version 440
#line 3 0
layout(location = 0) out vec4 fx_frag_color;
layout(std140, set = 1, binding = 0) uniform FxParams { mat4 u_mvp; vec4 u_tint; float u_time; };
#line 45 1

precision mediump float;
layout(set = 1, binding = 1) uniform sampler2D u_tex;


layout(location = 0) in vec2 v_uv;
void main()
{
    vec4 c = texture(u_tex, v_uv + vec2(u_time * 0.01, 0.0));
    fx_frag_color = c * u_tint;
}
