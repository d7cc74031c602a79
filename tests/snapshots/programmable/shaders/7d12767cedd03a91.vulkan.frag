#version 440
#line 3 0
layout(location = 0) out vec4 fx_frag_color;
layout(std140, set = 1, binding = 0) uniform FxParams { mat4 u_mvp; vec4 u_tint; };
#line 57 1

precision mediump float;

void main()
{
    fx_frag_color = u_tint;
}
