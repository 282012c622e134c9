// seed_common.glsl: the seed program's tables and lighting (SPEC section 6), mirrored by
// glshade/seed.py (seed_light) line for line.
// Tables, TABLE_WIDTH texels a row, triangle t in drawing order:
//   u_ints   (RGBA32I) texel 4t: corner y (scan position, 1-based column), flags;
//            4t + 1: corner x (1-based row); 4t + 2, 4t + 3: the program's float64
//            slopes of edges 1-2, 1-3, 2-3 as (low, high) 32-bit halves
//   u_values (RGBA32F) texel 14t + 4k + j: corner k's normal, ka, kd, ks (j = 0..3);
//            14t + 12: centroid, ncoeff; 14t + 13: mean depth
uniform isampler2D u_ints;
uniform sampler2D u_values;
uniform vec3 u_Ia;
uniform vec3 u_camera_position;
#if N_LIGHTS > 0
uniform vec3 u_S[N_LIGHTS];
uniform vec3 u_I0[N_LIGHTS];
#endif

ivec2 table_at(int i) { return ivec2(i % TABLE_WIDTH, i / TABLE_WIDTH); }
ivec4 int_texel(int i) { return texelFetch(u_ints, table_at(i), 0); }
ivec3 corner_y(int tri) { return int_texel(4 * tri).xyz; }
ivec3 corner_x(int tri) { return int_texel(4 * tri + 1).xyz; }
vec3 corner_value(int tri, int k, int j) { return texelFetch(u_values, table_at(14 * tri + 4 * k + j), 0).xyz; }
vec4 centroid_ncoeff(int tri) { return texelFetch(u_values, table_at(14 * tri + 12), 0); }
float mean_depth(int tri) { return texelFetch(u_values, table_at(14 * tri + 13), 0).x; }

vec3 normc(vec3 v) {  // unit length; zero stays zero (the seed's normc)
    float n = length(v);
    return n == 0.0 ? v : v / n;
}

float spec_power(float c, float n) {  // max(c, 0)^n, with 0^0 = 1 as in NumPy
    if (n == 0.0) return 1.0;
    return c <= 0.0 ? 0.0 : pow(c, n);
}

// ka Ia + sum_i kd I0 max(N.L, 0) + ks I0 max(normc(R).normc(C - Pc), 0)^n, lit at the
// centroid Pc: L = normc(S - Pc), R = 2 N (N.L) - L with N as given (unnormalised), no
// [N.L > 0] gate, fatt = 1
vec3 seed_light(vec3 normal, vec3 ka, vec3 kd, vec3 ks, vec3 Pc, float ncoeff) {
    vec3 color = ka * u_Ia;
#if N_LIGHTS > 0
    vec3 V = normc(u_camera_position - Pc);
    for (int i = 0; i < N_LIGHTS; ++i) {
        vec3 L = normc(u_S[i] - Pc);
        float cos_a = dot(normal, L);
        color += kd * u_I0[i] * max(cos_a, 0.0);
        vec3 R = 2.0 * normal * cos_a - L;
        color += ks * u_I0[i] * spec_power(dot(normc(R), V), ncoeff);
    }
#endif
    return color;
}
