#version 440
#line 3 0
layout(std140, set = 1, binding = 0) uniform FxParams { mat4 mvp; vec3 baseColor; };
#line 178 1

layout(location = 0) in vec3 inPosition;

void main() { gl_Position = mvp * vec4(inPosition * 1.02, 1.0); }
