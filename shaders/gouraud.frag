#version 330 core
// Gouraud (and flat): the interpolated vertex colour.
#include "interpolation.glsl"
#include "output.glsl"

INTERPOLATION in vec3 v_color;

void main() {
    write_output(FROM_VARYING(v_color));
}
