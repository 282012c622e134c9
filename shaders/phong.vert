#version 330 core
// Phong: pass position, normal and material on; the fragment shader lights them.
#include "camera.glsl"
#include "interpolation.glsl"

in vec3 in_position;  // object space, relative to the mesh's centre
in vec3 in_normal;    // object space, unit or zero
#if LIGHTING_POINT_CENTROID
in vec3 in_centroid;
flat out vec3 v_centroid;
#endif
#if MATERIAL_PER_VERTEX
in vec3 in_ka;
in vec3 in_kd;
in vec3 in_ks;
INTERPOLATION out vec3 v_ka;
INTERPOLATION out vec3 v_kd;
INTERPOLATION out vec3 v_ks;
#endif
#ifdef TEXTURED
in vec2 in_uv;
smooth out vec2 v_uv;
#endif

INTERPOLATION out vec3 v_position_world;
INTERPOLATION out vec3 v_normal_world;

void main() {
    gl_Position = clip_position(in_position);
    v_position_world = TO_VARYING(world_position(in_position));
#ifdef NORMALS_RESCALED
    // a scaled pose changes the normals' lengths: renormalise before interpolating
    vec3 n = world_normal(in_normal);
    v_normal_world = TO_VARYING(length(n) > 1e-6 ? n / length(n) : vec3(0.0));
#else
    v_normal_world = TO_VARYING(world_normal(in_normal));
#endif
#if LIGHTING_POINT_CENTROID
    v_centroid = world_position(in_centroid);
#endif
#if MATERIAL_PER_VERTEX
    v_ka = TO_VARYING(in_ka);
    v_kd = TO_VARYING(in_kd);
    v_ks = TO_VARYING(in_ks);
#endif
#ifdef TEXTURED
    v_uv = UV_TO_VARYING(in_uv);
#endif
}
