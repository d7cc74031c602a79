#version 330 core
#line 3 0
layout(location = 0) in vec3 fx_position;
layout(std140) uniform FxTransforms { mat4 fx_world_view; mat4 fx_projection; mat4 fx_world_view_it; };
layout(location = 1) in vec3 fx_normal;
layout(location = 2) in vec2 fx_texcoord0;
#line 46 1

uniform mat4 wvp;
out vec3 vNormal;
out vec2 vUV;
layout(location = 13) in vec3 tangent;
out vec3 vTangent;
void main()
{
    gl_Position = wvp * vec4(fx_position, 1.0);
    vNormal = mat3(fx_world_view_it) * fx_normal;
    vTangent = tangent;
    vUV = vec4(fx_texcoord0, 0.0, 1.0).xy;
}
