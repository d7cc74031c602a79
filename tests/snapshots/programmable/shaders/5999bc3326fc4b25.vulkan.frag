#version 440
#line 3 0
layout(std140, set = 1, binding = 0) uniform FxParams { mat4 mvp; mat4 normalMatrix; vec3 baseColor; vec3 lightDir; float gain; };
#line 33 1

vec3 shade(vec3 n, vec3 l, vec3 c)
{
    return c * max(dot(normalize(n), normalize(l)), 0.0);
}
#line 1 2
// A cheap hash noise (no built-in noise on any target).
float hash12(vec2 p)
{
    return fract(sin(dot(p, vec2(12.9898, 78.233))) * 43758.5453);
}
#line 116 1




layout(set = 1, binding = 1) uniform samplerCube envMap;
layout(location = 0) in vec3 vNormal;
layout(location = 1) in vec2 vUV;
layout(location = 0) out vec4 fragColor;
void main()
{
    vec3 c = shade(vNormal, lightDir, baseColor) * gain;
    c += texture(envMap, normalize(vNormal)).rgb * 0.1 * hash12(vUV);
    fragColor = vec4(c, 0.6);
}
