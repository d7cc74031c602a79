#version 440
#line 3 0
layout(location = 0) out vec4 fx_frag_color;
layout(std140, set = 1, binding = 0) uniform FxParams { vec4 flatColor; };
#line 91 1


void main()
{
    fx_frag_color = flatColor;
}
