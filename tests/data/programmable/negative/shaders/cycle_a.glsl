// includes cycle_b.glsl, which includes this file again
#include "cycle_b.glsl"
float cycle_gain() { return 1.0; }
