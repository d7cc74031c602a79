#version 440
#line 3 0
layout(location = 0) out vec4 fx_frag_color;
layout(std140, set = 1, binding = 0) uniform FxParams { mat4 wvp; vec4 tint; vec3 lightDir; float levels; };
#line 60 1

#line 1 2
// Helpers for the toon effect; included by the fragment code, includes lighting.glsl
// from its own folder.
#line 1 3
// Diffuse term shared by the toon passes.
float lambert(vec3 n, vec3 l)
{
    return max(dot(normalize(n), normalize(l)), 0.0);
}
#line 4 2
float saturate1(float x) { return clamp(x, 0.0, 1.0); }
#line 62 1
layout(set = 1, binding = 1) uniform sampler2D diffuseMap;



layout(location = 0) in vec3 vNormal;
layout(location = 1) in vec2 vUV;
layout(location = 2) in vec3 vTangent;
void main()
{
    float d = lambert(vNormal, lightDir);
    d = floor(d * levels) / levels;
    fx_frag_color = texture(diffuseMap, vUV) * tint * saturate1(d + 0.2)
                 + vec4(vTangent * 0.0, 0.0);
}
