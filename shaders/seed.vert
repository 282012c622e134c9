#version 330 core
// seed.vert: the seed's own program (SPEC section 6), triangles in the painter's order
// (farthest first; GL keeps the order of a draw's primitives, no depth test). Each
// triangle is drawn as two quads holding every pixel it may write, one per part of its
// scan (before and after its second corner); seed.frag decides, by the program's
// scanline rule, which of their pixels the triangle writes and with what.
//   SHADING_PHONG 1: seed.frag interpolates normal, ka, kd, ks and lights each pixel
//                 0: Gouraud, the corner colours lit here, interpolated there
// The triangle's corners and values go to seed.frag flat (fetched once a vertex).
//   N_LIGHTS      point lights
//   TABLE_WIDTH   texels per row of the tables (glshade.gl.seed)
#include "seed_common.glsl"

uniform vec2 u_size;  // image columns, rows

flat out int v_tri;
flat out ivec3 v_y, v_x;  // the sorted corners' scan positions and span coordinates
flat out vec4 v_centroid_ncoeff;
flat out float v_depth;
#if SHADING_PHONG
flat out mat3 v_normal, v_ka, v_kd, v_ks;  // column k: sorted corner k's
#else
flat out mat3 v_color;  // column k: sorted corner k's colour, lit at the centroid
#endif

// the quad of part (0: scan positions y1..y2, 1: y2..y3) as a vertex of corner c (bit 0:
// the part's last column, bit 1: its upper row edge), in image pixels (col, row, row 0 at
// the top). A part's spans lie between two edges of the triangle that meet at a corner,
// and a rounded end is within 0.5 of its crossing: pixel x (1-based row) is written only
// if lo - 0.5 <= x <= hi + 0.5, its centre x - 0.5 in [lo - 1, hi]; the quad takes a
// quarter pixel more on each side
vec2 part_corner(ivec3 y, ivec3 x, int part, int c) {
    float q2 = (y.z == y.x) ? float(x.x)  // edge 1-3 at the second corner's scan position
                            : float(x.x) + float(y.y - y.x) * float(x.z - x.x) / float(y.z - y.x);
    float ya = float(part == 0 ? y.x : y.y);
    float yb = float(part == 0 ? y.y : y.z);
    float lo_a = part == 0 ? float(x.x) : min(float(x.y), q2);
    float hi_a = part == 0 ? float(x.x) : max(float(x.y), q2);
    float lo_b = part == 0 ? min(float(x.y), q2) : float(x.z);
    float hi_b = part == 0 ? max(float(x.y), q2) : float(x.z);
    if (ya == yb) {  // one column: a box
        lo_a = lo_b = min(lo_a, lo_b);
        hi_a = hi_b = max(hi_a, hi_b);
    }
    // the columns' pixel edges, y - 1 and y, at index coordinates y - 0.5 and y + 0.5
    float t = (c & 1) == 1 ? 0.5 : -0.5;
    float y_edge = ((c & 1) == 1 ? yb : ya) + t;
    float s = ya == yb ? 0.0 : (y_edge - ya) / (yb - ya);
    float row = (c & 2) == 2 ? mix(hi_a, hi_b, s) + 0.25 : mix(lo_a, lo_b, s) - 1.25;
    return vec2(y_edge - 0.5, row);
}

void main() {
    int tri = gl_VertexID / 12;  // two quads (parts) a triangle, two GL triangles a quad
    int part = (gl_VertexID / 6) % 2;
    int c = (0x312210 >> (4 * (gl_VertexID % 6))) & 3;  // corners 0 1 2, 2 1 3
    v_tri = tri;
    v_y = corner_y(tri);
    v_x = corner_x(tri);
    vec2 p = part_corner(v_y, v_x, part, c);
    gl_Position = vec4(2.0 * p.x / u_size.x - 1.0, 1.0 - 2.0 * p.y / u_size.y, 0.0, 1.0);
    v_centroid_ncoeff = centroid_ncoeff(tri);
    v_depth = mean_depth(tri);
    mat3 value[4];  // normal, ka, kd, ks; column k: corner k
    for (int j = 0; j < 4; ++j) {
        value[j] = mat3(corner_value(tri, 0, j), corner_value(tri, 1, j), corner_value(tri, 2, j));
    }
#if SHADING_PHONG
    v_normal = value[0];
    v_ka = value[1];
    v_kd = value[2];
    v_ks = value[3];
#else
    vec3 pc = v_centroid_ncoeff.xyz;
    float n = v_centroid_ncoeff.w;
    for (int k = 0; k < 3; ++k) {  // Gouraud: the colours at the corners
        v_color[k] = seed_light(value[0][k], value[1][k], value[2][k], value[3][k], pc, n);
    }
#endif
}
