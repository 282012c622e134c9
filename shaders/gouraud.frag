#version 330 core
// Gouraud (and flat): the interpolated vertex colour.
#include "interpolation.glsl"
#include "output.glsl"

INTERPOLATION in vec3 v_color;
#ifdef OUTPUT_NORMALS
INTERPOLATION in vec3 v_normal_world;
#endif

void main() {
    write_output(FROM_VARYING(v_color));
#ifdef OUTPUT_NORMALS
    vec3 n = FROM_VARYING(v_normal_world);  // lighting.glsl's safe_normalize, inlined
    out_normal = vec4(length(n) > 1e-6 ? n / length(n) : vec3(0.0), 0.0);
#endif
}
