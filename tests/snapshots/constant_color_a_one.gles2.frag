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

void main()
{
    vec4 fxEmission = fx_emission;
    vec4 fxTransparent = fx_transparent;
    float fxTransparency = fx_transparency;

    vec3 fxColor = fxEmission.rgb;

    float fxAlpha = clamp(fxTransparent.a * fxTransparency, 0.0, 1.0);
    gl_FragColor = vec4(fxColor, fxAlpha);
}
