#version 330 core
// estimate.frag: Gouraud's error against Phong on each triangle, for the error budget
// (RenderOptions.max_error). One fragment per mesh triangle (face = row * TABLE_WIDTH +
// column of a float target): f_error = the largest channel difference between Phong
// (interpolate P, N, k, light per point, as phong.frag) and Gouraud (interpolate the
// corner colours of estimate.vert's first pass) over the centroid and the edge midpoints.
// The fragment stage, not a vertex pass, because a CPU rasteriser (llvmpipe) shades
// fragments on all its threads and vertices on one.
// The mesh comes in tables: texture texel i (at column i % TABLE_WIDTH, row i /
// TABLE_WIDTH) holds row i of an array: faces, vertex positions, normals, materials and
// the corner colours. glshade/prepare.py:gouraud_error mirrors it in NumPy.
#include "camera.glsl"
#include "lighting.glsl"

uniform int u_n_faces;
uniform isampler2D u_face_vertices;     // (T, 3) vertex indices
uniform sampler2D u_vertex_positions;   // object space, relative to the mesh's centre
uniform sampler2D u_vertex_normals;     // object space
uniform sampler2D u_corner_colors;      // the first pass: per vertex, or per corner
#if MATERIAL_PER_VERTEX
uniform sampler2D u_vertex_kd;
uniform sampler2D u_vertex_ks;
#else
uniform vec3 u_kd;
uniform vec3 u_ks;
#endif

out float f_error;

ivec2 texel(int i) {
    return ivec2(i % TABLE_WIDTH, i / TABLE_WIDTH);
}

vec3 row(sampler2D table, int i) {
    return texelFetch(table, texel(i), 0).xyz;
}

vec3 mix3(vec3 b, vec3 a0, vec3 a1, vec3 a2) {
    return b.x * a0 + b.y * a1 + b.z * a2;
}

void main() {
    int face = int(gl_FragCoord.y) * TABLE_WIDTH + int(gl_FragCoord.x);
    if (face >= u_n_faces) {
        f_error = 0.0;
        return;
    }
    ivec3 v = texelFetch(u_face_vertices, texel(face), 0).xyz;
#if COLORS_PER_CORNER
    ivec3 c = 3 * face + ivec3(0, 1, 2);
#else
    ivec3 c = v;
#endif
    vec3 p0 = row(u_vertex_positions, v.x), p1 = row(u_vertex_positions, v.y),
         p2 = row(u_vertex_positions, v.z);
#if LIGHTING_POINT_CENTROID
    vec3 mid = world_position((p0 + p1 + p2) / 3.0);  // the triangle's centroid
    vec3 P0 = mid, P1 = mid, P2 = mid;
#else
    vec3 P0 = world_position(p0), P1 = world_position(p1), P2 = world_position(p2);
#endif
    vec3 M0 = world_normal(row(u_vertex_normals, v.x));
    vec3 M1 = world_normal(row(u_vertex_normals, v.y));
    vec3 M2 = world_normal(row(u_vertex_normals, v.z));
#ifdef NORMALS_RESCALED
    M0 = safe_normalize(M0), M1 = safe_normalize(M1), M2 = safe_normalize(M2);  // phong.vert
#endif
    vec3 C0 = row(u_corner_colors, c.x), C1 = row(u_corner_colors, c.y),
         C2 = row(u_corner_colors, c.z);
#if MATERIAL_PER_VERTEX
    vec3 kd0 = row(u_vertex_kd, v.x), kd1 = row(u_vertex_kd, v.y), kd2 = row(u_vertex_kd, v.z);
    vec3 ks0 = row(u_vertex_ks, v.x), ks1 = row(u_vertex_ks, v.y), ks2 = row(u_vertex_ks, v.z);
#else
    vec3 kd0 = u_kd, kd1 = u_kd, kd2 = u_kd;
    vec3 ks0 = u_ks, ks1 = u_ks, ks2 = u_ks;
#endif
    // prepare.ESTIMATE_POINTS, the one definition, as program_key writes it
    vec3 points[NUM_ESTIMATE_POINTS] = ESTIMATE_POINTS;
    float error = 0.0;
    for (int i = 0; i < NUM_ESTIMATE_POINTS; ++i) {
        vec3 b = points[i];
        vec3 phong = phong_light(mix3(b, P0, P1, P2), safe_normalize(mix3(b, M0, M1, M2)),
                                 vec3(0.0),  // ambient: TERM_AMBIENT 0 (estimate_options)
                                 mix3(b, kd0, kd1, kd2), mix3(b, ks0, ks1, ks2));
        vec3 d = abs(phong - mix3(b, C0, C1, C2));
        error = max(error, max(d.x, max(d.y, d.z)));
    }
    f_error = error;
}
