#version 440

const int FX_MAX_LIGHTS = 8;

layout(std140, set = 0, binding = 1) uniform FxLights {
    vec4 fx_light_color[8];
    vec4 fx_light_position[8];
    vec4 fx_light_direction[8];
    vec4 fx_light_attenuation[8];
    int fx_light_count;
};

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

layout(set = 1, binding = 1) uniform sampler2D fx_diffuse_sampler;
layout(set = 1, binding = 2) uniform sampler2D fx_transparent_sampler;

layout(location = 0) in vec3 fxv_position;
layout(location = 1) in vec3 fxv_normal;
layout(location = 2) in vec2 fxv_texcoord0;

layout(location = 0) out vec4 fx_frag_color;

const float FX_AMBIENT = 1.0;
const float FX_DIRECTIONAL = 2.0;
const float FX_SPOT = 4.0;

// x^e with 0^0 = 1, so that a missing shininess (0) gives the formula's value everywhere.
float fx_pow(float x, float e)
{
    if (e <= 0.0) {
        return 1.0;
    }
    return x <= 0.0 ? 0.0 : pow(x, e);
}

void main()
{
    vec4 fxEmission = fx_emission;
    vec4 fxAmbient = fx_ambient;
    vec4 fxDiffuse = texture(fx_diffuse_sampler, fxv_texcoord0);
    vec4 fxSpecular = fx_specular;
    float fxShininess = fx_shininess;
    vec4 fxTransparent = texture(fx_transparent_sampler, fxv_texcoord0);
    float fxTransparency = fx_transparency;

    vec3 fxColor = fxEmission.rgb;
    vec3 fxN = normalize(fxv_normal);
    vec3 fxI = normalize(-fxv_position);
    vec3 fxAmbientLight = vec3(0.0);
    vec3 fxDiffuseLight = vec3(0.0);
    vec3 fxSpecularLight = vec3(0.0);
    for (int i = 0; i < FX_MAX_LIGHTS; i++) {
        if (i >= fx_light_count) {
            break;
        }
        vec4 fxLightColor = fx_light_color[i];
        float fxType = fxLightColor.a;
        if (fxType < FX_AMBIENT - 0.5) {
            continue;
        }
        if (fxType < FX_AMBIENT + 0.5) {
            fxAmbientLight += fxLightColor.rgb;
            continue;
        }
        vec3 fxL;
        float fxScale = 1.0;
        if (fxType < FX_DIRECTIONAL + 0.5) {
            fxL = normalize(-fx_light_direction[i].xyz);
        } else {
            vec3 fxToLight = fx_light_position[i].xyz - fxv_position;
            float fxDistance = length(fxToLight);
            fxL = fxToLight / max(fxDistance, 0.0001);
            vec4 fxK = fx_light_attenuation[i];
            fxScale = 1.0 / max(fxK.x + fxK.y * fxDistance + fxK.z * fxDistance * fxDistance,
                                0.0001);
            if (fxType > FX_SPOT - 0.5) {
                float fxCos = dot(-fxL, normalize(fx_light_direction[i].xyz));
                fxScale *= fxCos >= fx_light_direction[i].w ? fx_pow(max(fxCos, 0.0), fxK.w)
                                                            : 0.0;
            }
        }
        vec3 fxRadiance = fxLightColor.rgb * fxScale;
        fxDiffuseLight += fxRadiance * max(dot(fxN, fxL), 0.0);
        vec3 fxH = normalize(fxL + fxI);
        fxSpecularLight += fxRadiance * fx_pow(max(dot(fxN, fxH), 0.0), fxShininess);
    }
    fxColor += fxAmbient.rgb * fxAmbientLight + fxDiffuse.rgb * fxDiffuseLight;
    fxColor += fxSpecular.rgb * fxSpecularLight;

    float fxAlpha = 1.0 - clamp(fxTransparent.a * fxTransparency, 0.0, 1.0);
    fx_frag_color = vec4(fxColor, fxAlpha);
}
