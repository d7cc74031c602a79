#version 440
#line 3 0
layout(location = 0) in vec3 fx_position;
layout(std140, set = 0, binding = 0) uniform FxTransforms { mat4 fx_world_view; mat4 fx_projection; mat4 fx_world_view_it; };
layout(location = 1) in vec3 fx_normal;
layout(location = 2) in vec2 fx_texcoord0;
layout(std140, set = 1, binding = 0) uniform FxParams { mat4 wvp; vec4 tint; vec3 lightDir; float levels; };
#line 46 1


layout(location = 0) out vec3 vNormal;
layout(location = 1) out vec2 vUV;
layout(location = 13) in vec3 tangent;
layout(location = 2) out vec3 vTangent;
void main()
{
    gl_Position = wvp * vec4(fx_position, 1.0);
    vNormal = mat3(fx_world_view_it) * fx_normal;
    vTangent = tangent;
    vUV = vec4(fx_texcoord0, 0.0, 1.0).xy;
}
