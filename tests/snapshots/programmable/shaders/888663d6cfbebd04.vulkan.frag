#version 440
#line 3 0
layout(location = 0) out vec4 fx_frag_color;
layout(std140, set = 1, binding = 0) uniform FxParams { float outlineWidth; vec4 outlineColor; float outlineAlpha; };
#line 77 1



void main()
{
    fx_frag_color = vec4(outlineColor.rgb, outlineAlpha);
}
