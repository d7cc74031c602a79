#version 330 core
#line 3 0
layout(location = 0) out vec4 fx_frag_color;
#line 91 1

uniform vec4 flatColor;
void main()
{
    fx_frag_color = flatColor;
}
