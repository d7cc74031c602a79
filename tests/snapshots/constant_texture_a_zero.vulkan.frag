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

layout(location = 0) out vec4 fx_frag_color;

void main()
{
    vec4 fxEmission = texture(fx_emission_sampler, fxv_texcoord0);
    vec4 fxTransparent = texture(fx_transparent_sampler, fxv_texcoord0);
    float fxTransparency = fx_transparency;

    vec3 fxColor = fxEmission.rgb;

    float fxAlpha = 1.0 - clamp(fxTransparent.a * fxTransparency, 0.0, 1.0);
    fx_frag_color = vec4(fxColor, fxAlpha);
}
