#version 330 core
// seed.frag: which pixels of its box a triangle writes, by the seed's program (SPEC 6),
// and their colour. The image's column is the scan position y, its row the span
// coordinate x, both 1-based as the program indexes. At scan y the active edges cross
// at x1, x2; the pixels written are round(x1) : round(x2), both ends included, with
// MATLAB's round (half away from zero) and v(x) = v1 - (v1 - v2) / (a - b) * (a - x)
// between the rounded ends a, b (v1 where a == b).
// Exact: corners are integers, so each crossing is the rational (xa dy + j dx) / dy and
// is rounded in integers. Only where it is exactly on x.5 does the program's float64
// sum decide, landing either side of it: with SEED_FP64 that sum is redone here, in
// double, the program's own slope added j times; without it the tie rounds up.
//   SEED_FP64  1: GL_ARB_gpu_shader_fp64 (or GL 4.0): ties as the program rounds them
#if SEED_FP64
#extension GL_ARB_gpu_shader_fp64 : require
#endif
#include "seed_common.glsl"

uniform int u_rows;

flat in int v_tri;
#if !SHADING_PHONG
flat in vec3 v_color0, v_color1, v_color2;  // per sorted corner
#endif

out vec4 out_color;  // rgb: colour, unclamped; a: the triangle's mean depth (> 0: covered)

// num / den (den > 0) rounded half away from zero (MATLAB's round); tie: exactly on
// x.5. r = floor((2 num + den) / (2 den)) rounds half up: a float guess within one of it,
// corrected by integer products (llvmpipe scalarises integer division)
int round_ratio(int num, int den, out bool tie) {
    int twice = 2 * num + den;
    int r = int(floor(float(num) / float(den) + 0.5));
    if (2 * den * r > twice) {
        r -= 1;
    } else if (2 * den * (r + 1) <= twice) {
        r += 1;
    }
    tie = 2 * den * r == twice;
    return (tie && num < 0) ? r - 1 : r;  // half away from zero below zero too
}

// the crossing at scan of the edge from corner (xa, ya) to (xb, yb), ya < yb, rounded;
// edge: 0, 1, 2 for corners 1-2, 1-3, 2-3 (its slope in the table)
int crossing(int xa, int ya, int xb, int yb, int scan, int edge) {
    int dy = yb - ya;
    int j = scan - ya;
    bool tie;
    int r = round_ratio(xa * dy + j * (xb - xa), dy, tie);
#if SEED_FP64
    if (tie && (int_texel(4 * v_tri).w & (1 << edge)) == 0) {  // float64 sums not exact
        ivec4 s = int_texel(4 * v_tri + 2 + edge / 2);
        ivec2 halves = (edge % 2 == 0) ? s.xy : s.zw;
        double slope = packDouble2x32(uvec2(halves));
        double v = double(xa);
        for (int i = 0; i < j; ++i) v += slope;  // as the program adds, one step at a time
        double t = trunc(v);
        r = int(t) + ((abs(v - t) >= 0.5lf) ? int(sign(v)) : 0);
    }
#endif
    return r;
}

vec3 value_at(int tri, int k, int j) {  // corner k's value j
#if SHADING_PHONG
    return corner_value(tri, k, j);
#else
    return k == 0 ? v_color0 : (k == 1 ? v_color1 : v_color2);
#endif
}

void main() {
    int tri = v_tri;
    ivec3 y = corner_y(tri);
    ivec3 x = corner_x(tri);
    int scan = int(gl_FragCoord.x) + 1;  // 1-based column
    int here = u_rows - int(gl_FragCoord.y);  // 1-based row (GL's rows are bottom-up)
    if (scan < y.x || scan > y.z) discard;
    const int N_VALUES = SHADING_PHONG == 1 ? 4 : 1;
    int a, b;  // the rounded crossings of edge 1 (corner 1-2, then 2-3) and edge 2 (1-3)
    float w1, w2;  // their weights along their edges, from the first corner to the second
    int k1a, k1b, k2a, k2b;  // the edges' corners
    if (y.x == y.z) {  // one scanline: corner 1 to corner 3
        a = x.x; b = x.z; k1a = 0; k1b = 0; k2a = 2; k2b = 2; w1 = 0.0; w2 = 0.0;
    } else {
        k2a = 0; k2b = 2;
        if (y.y == y.z && scan == y.z) {  // flat bottom, last scanline: corner 3 itself
            b = x.z; w2 = 1.0;
        } else {
            b = crossing(x.x, y.x, x.z, y.z, scan, 1);
            w2 = float(scan - y.x) / float(y.z - y.x);
        }
        if (scan < y.y) {
            a = crossing(x.x, y.x, x.y, y.y, scan, 0); k1a = 0; k1b = 1;
            w1 = float(scan - y.x) / float(y.y - y.x);
        } else if (y.y == y.z) {  // on the second corner's scanline, the last one
            a = x.y; k1a = 1; k1b = 1; w1 = 0.0;
        } else {
            a = crossing(x.y, y.y, x.z, y.z, scan, 2); k1a = 1; k1b = 2;
            w1 = float(scan - y.y) / float(y.z - y.y);
        }
    }
    if (here < min(a, b) || here > max(a, b)) discard;
    float t = (a == b) ? 0.0 : float(a - here) / float(a - b);  // v = v1 - (v1 - v2) t
    vec3 v[4];
    for (int j = 0; j < N_VALUES; ++j) {
        vec3 v1 = mix(value_at(tri, k1a, j), value_at(tri, k1b, j), w1);
        vec3 v2 = mix(value_at(tri, k2a, j), value_at(tri, k2b, j), w2);
        v[j] = v1 - (v1 - v2) * t;
    }
#if SHADING_PHONG
    vec4 pc = centroid_ncoeff(tri);
    vec3 color = seed_light(v[0], v[1], v[2], v[3], pc.xyz, pc.w);
#else
    vec3 color = v[0];
#endif
    out_color = vec4(color, mean_depth(tri));
}
