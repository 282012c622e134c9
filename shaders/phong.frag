#version 330 core
// Phong: SPEC section 4 per fragment, with the interpolated normal renormalised.
#include "lighting.glsl"
#include "output.glsl"

INTERPOLATION in vec3 v_position_world;
INTERPOLATION in vec3 v_normal_world;
#if LIGHTING_POINT_CENTROID
flat in vec3 v_centroid;
#endif
#if MATERIAL_PER_VERTEX
INTERPOLATION in vec3 v_ka;
INTERPOLATION in vec3 v_kd;
INTERPOLATION in vec3 v_ks;
#else
uniform vec3 u_ka;
uniform vec3 u_kd;
uniform vec3 u_ks;
#define v_ka u_ka
#define v_kd u_kd
#define v_ks u_ks
#endif

void main() {
#if LIGHTING_POINT_CENTROID
    vec3 P = v_centroid;
#else
    vec3 P = v_position_world;
#endif
    write_output(phong_light(P, safe_normalize(v_normal_world), v_ka, v_kd, v_ks));
}
