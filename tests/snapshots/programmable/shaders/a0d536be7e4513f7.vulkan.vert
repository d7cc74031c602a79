#version 440
#line 3 0
layout(std140, set = 1, binding = 0) uniform FxParams { mat4 u_mvp; vec4 u_tint; };
#line 34 1

layout(location = 0) in vec4 a_position;
layout(location = 2) in vec2 a_uv;

vec2 v_uv;
void main()
{
    v_uv = a_uv;
    gl_Position = u_mvp * a_position;
}
