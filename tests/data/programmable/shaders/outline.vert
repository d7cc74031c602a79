// Outline pass: push the silhouette out along the normal (GLSL 1.10, compatibility).
uniform float outlineWidth;
void main()
{
    vec4 p = gl_Vertex + vec4(gl_Normal * outlineWidth, 0.0);
    gl_Position = gl_ModelViewProjectionMatrix * p;
}
