#version 100
precision highp float;

uniform mat4 fx_world_view;
uniform mat4 fx_projection;
uniform mat4 fx_world_view_it;

attribute vec3 fx_position;
attribute vec3 fx_normal;

varying vec3 fxv_position;
varying vec3 fxv_normal;

void main()
{
    vec4 fxViewPosition = fx_world_view * vec4(fx_position, 1.0);
    fxv_position = fxViewPosition.xyz;
    fxv_normal = (fx_world_view_it * vec4(fx_normal, 0.0)).xyz;
    gl_Position = fx_projection * fxViewPosition;
}
