#version 330 core
// seed.frag: which pixels of its quads a triangle writes, by the seed's program
// (SPEC section 6), and their colour. The image's column is the scan position y, its row
// the span coordinate x, both 1-based as the program indexes. At scan y the active edges cross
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
flat in ivec3 v_y, v_x;
flat in vec4 v_centroid_ncoeff;
flat in float v_depth;
#if SHADING_PHONG
flat in mat3 v_normal, v_ka, v_kd, v_ks;
#else
flat in mat3 v_color;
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

vec3 at_corner(int k) {  // weight 1 on sorted corner k
    return vec3(equal(ivec3(0, 1, 2), ivec3(k)));
}

void main() {
    ivec3 y = v_y;
    ivec3 x = v_x;
    int scan = int(gl_FragCoord.x) + 1;  // 1-based column
    int here = u_rows - int(gl_FragCoord.y);  // 1-based row (GL's rows are bottom-up)
    if (scan < y.x || scan > y.z) discard;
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
    // v1 = mix(corner k1a, corner k1b, w1), v2 likewise: v as weights on the corners
    vec3 weight = (1.0 - t) * mix(at_corner(k1a), at_corner(k1b), w1)
                + t * mix(at_corner(k2a), at_corner(k2b), w2);
#if SHADING_PHONG
    vec3 color = seed_light(v_normal * weight, v_ka * weight, v_kd * weight, v_ks * weight,
                            v_centroid_ncoeff.xyz, v_centroid_ncoeff.w);
#else
    vec3 color = v_color * weight;
#endif
    out_color = vec4(color, v_depth);
}
