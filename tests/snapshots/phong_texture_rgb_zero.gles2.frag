#version 100
#ifdef GL_FRAGMENT_PRECISION_HIGH
precision highp float;
#else
precision mediump float;
#endif

const int FX_MAX_LIGHTS = 4;

uniform vec4 fx_light_color[4];
uniform vec4 fx_light_position[4];
uniform vec4 fx_light_direction[4];
uniform vec4 fx_light_attenuation[4];
uniform int fx_light_count;

uniform vec4 fx_emission;
uniform vec4 fx_ambient;
uniform vec4 fx_diffuse;
uniform vec4 fx_specular;
uniform vec4 fx_reflective;
uniform vec4 fx_transparent;
uniform float fx_shininess;
uniform float fx_reflectivity;
uniform float fx_transparency;
uniform float fx_index_of_refraction;

uniform sampler2D fx_diffuse_sampler;
uniform sampler2D fx_transparent_sampler;

varying vec3 fxv_position;
varying vec3 fxv_normal;
varying vec2 fxv_texcoord0;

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

float fx_luminance(vec3 c)
{
    return dot(c, vec3(0.212671, 0.715160, 0.072169));
}

void main()
{
    vec4 fxEmission = fx_emission;
    vec4 fxAmbient = fx_ambient;
    vec4 fxDiffuse = texture2D(fx_diffuse_sampler, fxv_texcoord0);
    vec4 fxSpecular = fx_specular;
    float fxShininess = fx_shininess;
    vec4 fxTransparent = texture2D(fx_transparent_sampler, fxv_texcoord0);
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
        vec3 fxR = reflect(-fxL, fxN);
        fxSpecularLight += fxRadiance * fx_pow(max(dot(fxR, fxI), 0.0), fxShininess);
    }
    fxColor += fxAmbient.rgb * fxAmbientLight + fxDiffuse.rgb * fxDiffuseLight;
    fxColor += fxSpecular.rgb * fxSpecularLight;

    float fxAlpha = 1.0 - clamp(fx_luminance(fxTransparent.rgb) * fxTransparency, 0.0, 1.0);
    gl_FragColor = vec4(fxColor, fxAlpha);
}
