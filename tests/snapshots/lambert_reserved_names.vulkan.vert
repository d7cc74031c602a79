#version 440

layout(std140, set = 0, binding = 0) uniform FxTransforms {
    mat4 fx_world_view;
    mat4 fx_projection;
    mat4 fx_world_view_it;
};

layout(location = 0) in vec3 fx_position;
layout(location = 1) in vec3 fx_normal;
layout(location = 2) in vec2 fx_texcoord0;
layout(location = 4) in vec2 fx_texcoord2;

layout(location = 0) out vec3 fxv_position;
layout(location = 1) out vec3 fxv_normal;
layout(location = 2) out vec2 fxv_texcoord0;
layout(location = 4) out vec2 fxv_texcoord2;

void main()
{
    vec4 fxViewPosition = fx_world_view * vec4(fx_position, 1.0);
    fxv_position = fxViewPosition.xyz;
    fxv_normal = (fx_world_view_it * vec4(fx_normal, 0.0)).xyz;
    fxv_texcoord0 = fx_texcoord0;
    fxv_texcoord2 = fx_texcoord2;
    gl_Position = fx_projection * fxViewPosition;
}
