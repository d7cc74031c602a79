#version 440
#line 3 0
layout(std140, set = 0, binding = 0) uniform FxTransforms { mat4 fx_world_view; mat4 fx_projection; mat4 fx_world_view_it; };
layout(location = 0) in vec3 fx_position;
#line 85 1

void main()
{
    gl_Position = (fx_projection * (fx_world_view * vec4(fx_position, 1.0)));
}
