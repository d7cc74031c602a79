#version 330 core
#line 187 1

uniform vec3 baseColor;
layout(location = 0) out vec4 glow;
void main() { glow = vec4(baseColor * 0.25, 1.0); }
