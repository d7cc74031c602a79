#version 330 core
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

uniform vec3 baseColor;
uniform vec3 lightDir;
uniform float gain;
uniform samplerCube envMap;
in vec3 vNormal;
in vec2 vUV;
layout(location = 0) out vec4 fragColor;
void main()
{
    vec3 c = shade(vNormal, lightDir, baseColor) * gain;
    c += texture(envMap, normalize(vNormal)).rgb * 0.1 * hash12(vUV);
    fragColor = vec4(c, 0.6);
}
