// Helpers for the toon effect; included by the fragment code, includes lighting.glsl
// from its own folder.
#include "lighting.glsl"
float saturate1(float x) { return clamp(x, 0.0, 1.0); }
