#version 440
#line 3 0
layout(std140, set = 1, binding = 0) uniform FxParams { mat4 mvp; vec3 baseColor; };
#line 187 1


layout(location = 0) out vec4 glow;
void main() { glow = vec4(baseColor * 0.25, 1.0); }
