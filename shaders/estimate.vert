#version 330 core
// estimate.vert: the error budget's (RenderOptions.max_error) two passes, see estimate.frag.
//   ESTIMATE_CORNERS 1: transform feedback of one point per vertex (or corner): v_color,
//   the colour gouraud.vert gives it;
//   ESTIMATE_CORNERS 0: a triangle over the whole viewport, for estimate.frag's one
//   fragment per mesh triangle.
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
void main() {  // the viewport's cover: (-1, -1), (3, -1), (-1, 3)
    vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);
    gl_Position = vec4(p, 0.0, 1.0);
}
#endif
