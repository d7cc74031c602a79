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

layout(location = 0) out vec4 fx_frag_color;

void main()
{
    vec4 fxEmission = fx_emission;

    vec3 fxColor = fxEmission.rgb;

    float fxAlpha = 1.0;
    fx_frag_color = vec4(fxColor, fxAlpha);
}
