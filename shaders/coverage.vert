#version 330 core
// The coverage pass (glshade/gl/coverage.py): an object's triangles where its own render
// puts them, clip_position as every shading program computes it, nothing else.
#include "camera.glsl"

in vec3 in_position;  // object space, relative to the mesh's centre

void main() {
    gl_Position = clip_position(in_position);
}
