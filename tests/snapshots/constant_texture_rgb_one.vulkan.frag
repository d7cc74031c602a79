#version 440

layout(std140, set = 1, binding = 0) uniform FxMaterial {
    vec4 fx_emission;
    vec4 fx_ambient;
    vec4 fx_diffuse;
    vec4 fx_specular;
    vec4 fx_reflective;
    vec4 fx_transparent;
    float fx_shininess;
    float fx_reflectivity;
    float fx_transparency;
    float fx_index_of_refraction;
};

layout(set = 1, binding = 1) uniform sampler2D fx_emission_sampler;
layout(set = 1, binding = 2) uniform sampler2D fx_transparent_sampler;

layout(location = 2) in vec2 fxv_texcoord0;

layout(location = 0, index = 0) out vec4 fx_frag_color;
layout(location = 0, index = 1) out vec4 fx_frag_factor;

float fx_luminance(vec3 c)
{
    return dot(c, vec3(0.212671, 0.715160, 0.072169));
}

void main()
{
    vec4 fxEmission = texture(fx_emission_sampler, fxv_texcoord0);
    vec4 fxTransparent = texture(fx_transparent_sampler, fxv_texcoord0);
    float fxTransparency = fx_transparency;

    vec3 fxColor = fxEmission.rgb;

    float fxAlpha = 1.0;
    fx_frag_color = vec4(fxColor, fxAlpha);
    vec3 fxFactor = clamp(fxTransparent.rgb * fxTransparency, 0.0, 1.0);
    fx_frag_factor = vec4(fxFactor, clamp(fx_luminance(fxTransparent.rgb) * fxTransparency, 0.0, 1.0));
}
