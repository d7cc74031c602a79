#version 440
#line 3 0
layout(std140, set = 1, binding = 0) uniform FxParams { mat4 mvp; mat4 normalMatrix; vec3 baseColor; vec3 lightDir; float gain; };
#line 95 1

layout(location = 0) in vec3 inPosition;
layout(location = 1) in vec3 inNormal;
layout(location = 2) in vec2 inUV;


layout(location = 0) out vec3 vNormal;
layout(location = 1) out vec2 vUV;
void main()
{
    vNormal = mat3(normalMatrix) * inNormal;
    vUV = inUV;
    gl_Position = mvp * vec4(inPosition, 1.0);
}
