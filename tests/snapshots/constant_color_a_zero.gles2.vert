#version 100
precision highp float;

uniform mat4 fx_world_view;
uniform mat4 fx_projection;
uniform mat4 fx_world_view_it;

attribute vec3 fx_position;

void main()
{
    vec4 fxViewPosition = fx_world_view * vec4(fx_position, 1.0);
    gl_Position = fx_projection * fxViewPosition;
}
