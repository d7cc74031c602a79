#version 100
#ifdef GL_FRAGMENT_PRECISION_HIGH
precision highp float;
#else
precision mediump float;
#endif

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

uniform sampler2D fx_emission_sampler;
uniform sampler2D fx_transparent_sampler;

varying vec2 fxv_texcoord0;

void main()
{
    vec4 fxEmission = texture2D(fx_emission_sampler, fxv_texcoord0);
    vec4 fxTransparent = texture2D(fx_transparent_sampler, fxv_texcoord0);
    float fxTransparency = fx_transparency;

    vec3 fxColor = fxEmission.rgb;

    float fxAlpha = clamp(fxTransparent.a * fxTransparency, 0.0, 1.0);
    gl_FragColor = vec4(fxColor, fxAlpha);
}
