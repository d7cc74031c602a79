#version 330 core
#line 34 1

layout(location = 0) in vec4 a_position;
layout(location = 2) in vec2 a_uv;
uniform mat4 u_mvp;
vec2 v_uv;
void main()
{
    v_uv = a_uv;
    gl_Position = u_mvp * a_position;
}
