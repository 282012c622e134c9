#version 330 core
// estimate.vert: Gouraud's error against Phong on each triangle, for the error budget
// (RenderOptions.max_error), in two transform-feedback passes of points:
//   ESTIMATE_CORNERS 1: one point per vertex (or corner): the colour gouraud.vert gives it;
//   ESTIMATE_CORNERS 0: one point per triangle: v_error = the largest channel difference
//   between Phong (interpolate P, N, k, light per point, as phong.frag) and Gouraud
//   (interpolate the corner colours) over the centroid and the edge midpoints.
// glshade/prepare.py:gouraud_error mirrors it in NumPy.
#include "camera.glsl"
#include "lighting.glsl"

#if ESTIMATE_CORNERS
in vec3 in_position;  // object space, relative to the mesh's centre
in vec3 in_normal;
#if LIGHTING_POINT_CENTROID
in vec3 in_centroid;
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

out vec3 v_color;

void main() {
#if LIGHTING_POINT_CENTROID
    vec3 P = world_position(in_centroid);
#else
    vec3 P = world_position(in_position);
#endif
    v_color = phong_light(P, safe_normalize(world_normal(in_normal)), in_ka, in_kd, in_ks);
}

#else
in vec3 in_p0;  // corners, object space relative to the mesh's centre
in vec3 in_p1;
in vec3 in_p2;
in vec3 in_n0;  // corner normals, object space
in vec3 in_n1;
in vec3 in_n2;
in vec3 in_c0;  // corner colours from the first pass
in vec3 in_c1;
in vec3 in_c2;
// ambient is left out of the estimate (ka Ia is linear, the same under both shadings),
// which also keeps this pass within 16 vertex inputs
uniform vec3 u_ka;
#define in_ka0 u_ka
#define in_ka1 u_ka
#define in_ka2 u_ka
#if MATERIAL_PER_VERTEX
in vec3 in_kd0; in vec3 in_kd1; in vec3 in_kd2;
in vec3 in_ks0; in vec3 in_ks1; in vec3 in_ks2;
#else
uniform vec3 u_kd;
uniform vec3 u_ks;
#define in_kd0 u_kd
#define in_kd1 u_kd
#define in_kd2 u_kd
#define in_ks0 u_ks
#define in_ks1 u_ks
#define in_ks2 u_ks
#endif

out float v_error;

vec3 mix3(vec3 b, vec3 a0, vec3 a1, vec3 a2) {
    return b.x * a0 + b.y * a1 + b.z * a2;
}

void main() {
#if LIGHTING_POINT_CENTROID
    vec3 mid = world_position((in_p0 + in_p1 + in_p2) / 3.0);  // the triangle's centroid
    vec3 P0 = mid, P1 = mid, P2 = mid;
#else
    vec3 P0 = world_position(in_p0), P1 = world_position(in_p1), P2 = world_position(in_p2);
#endif
    vec3 M0 = world_normal(in_n0), M1 = world_normal(in_n1), M2 = world_normal(in_n2);
#ifdef NORMALS_RESCALED
    M0 = safe_normalize(M0), M1 = safe_normalize(M1), M2 = safe_normalize(M2);  // phong.vert
#endif
    vec3 points[4] = vec3[4](vec3(1.0 / 3.0), vec3(0.5, 0.5, 0.0), vec3(0.0, 0.5, 0.5),
                             vec3(0.5, 0.0, 0.5));
    float error = 0.0;
    for (int i = 0; i < 4; ++i) {
        vec3 b = points[i];
        vec3 phong = phong_light(mix3(b, P0, P1, P2), safe_normalize(mix3(b, M0, M1, M2)),
                                 mix3(b, in_ka0, in_ka1, in_ka2),
                                 mix3(b, in_kd0, in_kd1, in_kd2),
                                 mix3(b, in_ks0, in_ks1, in_ks2));
        vec3 d = abs(phong - mix3(b, in_c0, in_c1, in_c2));
        error = max(error, max(d.x, max(d.y, d.z)));
    }
    v_error = error;
}
#endif
