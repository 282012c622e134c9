#version 330 core
// Gouraud (and flat): SPEC section 4 at each vertex, colours interpolated.
// Flat shading feeds face normals and INTERPOLATION flat; the seed preset feeds the
// triangle centroid as the lighting point (LIGHTING_POINT_CENTROID).
#include "camera.glsl"
#include "lighting.glsl"
#include "interpolation.glsl"

in vec3 in_position;  // world space, relative to the scene origin
in vec3 in_normal;    // world space, unit or zero
#if LIGHTING_POINT_CENTROID
in vec3 in_centroid;  // world space: the triangle's centroid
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

void main() {
    gl_Position = clip_position(in_position);
#if LIGHTING_POINT_CENTROID
    vec3 P = in_centroid;
#else
    vec3 P = in_position;
#endif
    v_color = TO_VARYING(phong_light(P, safe_normalize(in_normal), in_ka, in_kd, in_ks));
}
