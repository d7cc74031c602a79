#version 440
#line 3 0
layout(location = 0) in vec3 fx_position;
layout(location = 1) in vec3 fx_normal;
layout(std140, set = 0, binding = 0) uniform FxTransforms { mat4 fx_world_view; mat4 fx_projection; mat4 fx_world_view_it; };
layout(std140, set = 1, binding = 0) uniform FxParams { float outlineWidth; vec4 outlineColor; float outlineAlpha; };
#line 1 1
// Outline pass: push the silhouette out along the normal (GLSL 1.10, compatibility).

void main()
{
    vec4 p = vec4(fx_position, 1.0) + vec4(fx_normal * outlineWidth, 0.0);
    gl_Position = (fx_projection * fx_world_view) * p;
}
