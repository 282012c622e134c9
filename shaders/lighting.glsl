// lighting.glsl: the Phong reflection model of SPEC section 4, once, for every shader.
// glshade/lighting.py mirrors this file function by function and line by line.
//
// Specialised by the program's #defines:
//   NUM_LIGHTS          number of point lights (0: the light functions are left out)
//   ATTENUATION         0: fatt = 1; 1: fatt = 1/(c0 + c1 d + c2 d^2) from u_attenuation
//   REFLECTION_BLINN    0: Phong's R.V; 1: Blinn's N.H
//   TERM_AMBIENT, TERM_DIFFUSE, TERM_SPECULAR   which terms phong_light adds up
// All positions are world space relative to the scene origin (see glshade/camera.py).

const float EPSILON = 1e-6;         // a shorter normal has no orientation
const float EPS_COS = 1e-6;         // N.L this small is 0: the light grazes the surface

uniform vec3 u_ambient_intensity;   // Ia
uniform vec3 u_camera_position;     // C
uniform float u_ncoeff;             // Phong exponent n >= 0
uniform float u_eps_distance;       // a light or the camera this close to P is "at" P
#if NUM_LIGHTS > 0
uniform vec3 u_light_position[NUM_LIGHTS];   // S
uniform vec3 u_light_intensity[NUM_LIGHTS];  // I0
#endif
#if ATTENUATION
uniform vec3 u_attenuation;         // c0, c1, c2
#endif

vec3 safe_normalize(vec3 v) {
    float len = length(v);
    return len > EPSILON ? v / len : vec3(0.0);  // zero vector: ambient only
}

float attenuation_factor(float d) {
#if ATTENUATION
    return 1.0 / (u_attenuation.x + u_attenuation.y * d + u_attenuation.z * d * d);
#else
    return 1.0;  // the seed's fatt = 1
#endif
}

// max(R.V, 0)^n for unit R and V. Near the highlight, float32 R.V has lost the digits a
// large n magnifies; 1 - R.V = |R - V|^2 / 2 keeps them, and exp(n log(R.V)) underflows
// to 0 for huge n, never NaN (pow(0, n) is undefined in GLSL).
float phong_factor(vec3 R, vec3 V, float ncoeff) {
    if (ncoeff == 0.0) return 1.0;  // max(R.V, 0)^0 = 1, R.V <= 0 included
    float r_dot_v = dot(R, V);
    if (r_dot_v <= 0.0) return 0.0;
    vec3 d = R - V;
    float x = 0.5 * dot(d, d);  // 1 - R.V
    float log_c = x < 0.01 ? -x * (1.0 + x * (0.5 + x * (1.0 / 3.0 + 0.25 * x)))  // log(1 - x)
                           : log(r_dot_v);
    return exp(ncoeff * log_c);
}

vec3 ambient_light(vec3 ka, vec3 Ia) {
    return ka * Ia;
}

// The unit direction L from P to a light at S and the distance d; false when the light
// is within u_eps_distance of P, where L = (S - P)/d would be 0/0.
bool light_vector(vec3 P, vec3 S, out vec3 L, out float d) {
    vec3 to_light = S - P;
    d = length(to_light);
    if (d <= u_eps_distance) return false;
    L = to_light / d;
    return true;
}

#if NUM_LIGHTS > 0
vec3 diffuse_light(vec3 P, vec3 N, vec3 kd, vec3 S[NUM_LIGHTS], vec3 I0[NUM_LIGHTS]) {
    vec3 total = vec3(0.0);
    for (int i = 0; i < NUM_LIGHTS; ++i) {
        vec3 L;
        float d;
        if (!light_vector(P, S[i], L, d)) continue;  // a light at P adds nothing
        total += attenuation_factor(d) * I0[i] * max(dot(N, L), 0.0);
    }
    return kd * total;
}

vec3 specular_light(vec3 P, vec3 N, vec3 C, vec3 ks, float ncoeff,
                    vec3 S[NUM_LIGHTS], vec3 I0[NUM_LIGHTS]) {
    vec3 to_camera = C - P;
    float dc = length(to_camera);
    if (dc <= u_eps_distance) return vec3(0.0);  // camera at P: no specular
    vec3 V = to_camera / dc;
    vec3 total = vec3(0.0);
    for (int i = 0; i < NUM_LIGHTS; ++i) {
        vec3 L;
        float d;
        if (!light_vector(P, S[i], L, d)) continue;  // a light at P adds nothing
        float n_dot_l = dot(N, L);
        if (n_dot_l <= EPS_COS) continue;  // [N.L > 0]: no highlight from behind
#if REFLECTION_BLINN
        float factor = phong_factor(N, safe_normalize(L + V), ncoeff);  // (N.H)^n
#else
        vec3 R = 2.0 * n_dot_l * N - L;
        float factor = phong_factor(R, V, ncoeff);  // (R.V)^n
#endif
        total += attenuation_factor(d) * I0[i] * factor;
    }
    return ks * total;
}
#endif

vec3 phong_light(vec3 P, vec3 N, vec3 ka, vec3 kd, vec3 ks) {
    vec3 color = vec3(0.0);
#if TERM_AMBIENT
    color += ambient_light(ka, u_ambient_intensity);
#endif
#if TERM_DIFFUSE
    color += diffuse_light(P, N, kd, u_light_position, u_light_intensity);
#endif
#if TERM_SPECULAR
    color += specular_light(P, N, u_camera_position, ks, u_ncoeff,
                            u_light_position, u_light_intensity);
#endif
    return color;
}
