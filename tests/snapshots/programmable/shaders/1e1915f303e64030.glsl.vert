#version 330 core
#line 95 1

layout(location = 0) in vec3 inPosition;
layout(location = 1) in vec3 inNormal;
layout(location = 2) in vec2 inUV;
uniform mat4 mvp;
uniform mat4 normalMatrix;
out vec3 vNormal;
out vec2 vUV;
void main()
{
    vNormal = mat3(normalMatrix) * inNormal;
    vUV = inUV;
    gl_Position = mvp * vec4(inPosition, 1.0);
}
