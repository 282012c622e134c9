#version 330 core
// Gouraud (and flat): the interpolated vertex colour.
#include "output.glsl"

INTERPOLATION in vec3 v_color;

void main() {
    write_output(v_color);
}
