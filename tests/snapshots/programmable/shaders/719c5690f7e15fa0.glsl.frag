#version 330 core
#line 3 0
layout(location = 0) out vec4 fx_frag_color;
#line 77 1

uniform vec4 outlineColor;
uniform float outlineAlpha;
void main()
{
    fx_frag_color = vec4(outlineColor.rgb, outlineAlpha);
}
