#version 100
#line 34 1

attribute vec4 a_position;
attribute vec2 a_uv;
uniform mat4 u_mvp;
varying vec2 v_uv;
void main()
{
    v_uv = a_uv;
    gl_Position = u_mvp * a_position;
}
