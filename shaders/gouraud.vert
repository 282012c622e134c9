#version 330 core
// Gouraud (and flat): SPEC section 4 at each vertex, colours interpolated.
// Flat shading feeds face normals and INTERPOLATION flat; the seed preset feeds the
// triangle centroid as the lighting point (LIGHTING_POINT_CENTROID).
#include "camera.glsl"
#include "lighting.glsl"
#include "interpolation.glsl"

in vec3 in_position;  // object space, relative to the mesh's centre
in vec3 in_normal;    // object space, unit or zero
#if LIGHTING_POINT_CENTROID
in vec3 in_centroid;  // object space: the triangle's centroid
#endif
#if MATERIAL_PER_VERTEX
in vec3 in_ka;
in vec3 in_kd;
in vec3 in_ks;
#else
uniform vec3 u_ka;
uniform vec3 u_kd;
uniform vec3 u_ks;
#define in_ka u_ka
#define in_kd u_kd
#define in_ks u_ks
#endif

INTERPOLATION out vec3 v_color;
#ifdef OUTPUT_NORMALS
INTERPOLATION out vec3 v_normal_world;
#endif

void main() {
    gl_Position = clip_position(in_position);
#if LIGHTING_POINT_CENTROID
    vec3 P = world_position(in_centroid);
#else
    vec3 P = world_position(in_position);
#endif
    vec3 N = safe_normalize(world_normal(in_normal));
    v_color = TO_VARYING(phong_light(P, N, in_ka, in_kd, in_ks));
#ifdef OUTPUT_NORMALS
    v_normal_world = TO_VARYING(N);
#endif
}
