// lighting.glsl: the Phong reflection model of SPEC section 4, once, for every shader.
// glshade/lighting.py mirrors this file function by function and line by line.
//
// Specialised by the program's #defines:
//   NUM_LIGHTS          number of point lights (0: the light functions are left out)
//   ATTENUATION         0: fatt = 1; 1: fatt = 1/(c0 + c1 d + c2 d^2) from u_attenuation
//   REFLECTION_BLINN    0: Phong's R.V; 1: Blinn's N.H
//   TERM_AMBIENT, TERM_DIFFUSE, TERM_SPECULAR   which terms phong_light adds up
// All positions are world space relative to the object's posed centre (see camera.glsl).

const float EPSILON = 1e-6;         // a shorter normal has no orientation
const float EPS_COS = 1e-6;         // N.L this small is 0: the light grazes the surface

uniform vec3 u_ambient_intensity;   // Ia
uniform vec3 u_camera_position;     // C
#ifdef ORTHOGRAPHIC
// SPEC section 15: a parallel projection's viewer is at infinity, so V = -z at every P.
// Each use of C below (all inside functions of P) then means the camera point P plus
// u_view_offset (-z times the object's size): V = (C - P)/|C - P| keeps its form, and a
// user's specular_light(P, N, C, ...) sees this C too (prepare.DrawItem.viewer).
uniform vec3 u_view_offset;
#define u_camera_position (P + u_view_offset)
#endif
uniform float u_ncoeff;             // Phong exponent n >= 0
uniform float u_eps_distance;       // a light or the camera this close to P is "at" P
#if NUM_LIGHTS > 0
uniform vec3 u_light_position[NUM_LIGHTS];   // S
#ifndef SHADOWS
uniform vec3 u_light_intensity[NUM_LIGHTS];  // I0
#endif
#ifdef SHADOWS
// SPEC section 14: the light functions read each light's I0 times its visibility at the
// point being lit (shadow_lights sets it), so every function, a user's too, shadows the
// diffuse and specular share of each light that casts, and never ambient
uniform vec3 u_light_intensity_unshadowed[NUM_LIGHTS];  // I0
vec3 u_light_intensity[NUM_LIGHTS];  // I0 vis
#endif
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
#ifdef LIGHT_CASTERS

// SPEC section 13's light casters, compiled only where the scene holds them: for a scene of point
// lights the assembler leaves every "#ifdef LIGHT_CASTERS" group out, so its program is
// exactly the point-light one.
//   NUM_DIRECTIONAL_LIGHTS, NUM_SPOT_LIGHTS   how many of each (undefined: none)
//   CASTER_DIFFUSE, CASTER_SPECULAR           which of the two terms they add
#ifdef NUM_DIRECTIONAL_LIGHTS
uniform vec3 u_directional_direction[NUM_DIRECTIONAL_LIGHTS];  // D: the way the light travels
#ifndef SHADOWS
uniform vec3 u_directional_intensity[NUM_DIRECTIONAL_LIGHTS];  // I0
#endif
#ifdef SHADOWS
uniform vec3 u_directional_intensity_unshadowed[NUM_DIRECTIONAL_LIGHTS];  // I0
vec3 u_directional_intensity[NUM_DIRECTIONAL_LIGHTS];  // I0 vis, as u_light_intensity
#endif
#endif
#ifdef NUM_SPOT_LIGHTS
uniform vec3 u_spot_position[NUM_SPOT_LIGHTS];   // S
uniform vec3 u_spot_direction[NUM_SPOT_LIGHTS];  // D: the cone's axis, unit
uniform vec2 u_spot_cos[NUM_SPOT_LIGHTS];        // cos(inner), cos(outer)
#ifndef SHADOWS
uniform vec3 u_spot_intensity[NUM_SPOT_LIGHTS];  // I0
#endif
#ifdef SHADOWS
uniform vec3 u_spot_intensity_unshadowed[NUM_SPOT_LIGHTS];  // I0
vec3 u_spot_intensity[NUM_SPOT_LIGHTS];  // I0 vis, as u_light_intensity
#endif
#endif

// The unit direction V from P to the camera C; false when the camera is at P.
bool view_vector(vec3 P, vec3 C, out vec3 V) {
    vec3 to_camera = C - P;
    float dc = length(to_camera);
    V = vec3(0.0);
    if (dc <= u_eps_distance) return false;
    V = to_camera / dc;
    return true;
}

// One light seen along unit L: kd max(N.L, 0) + ks [N.L > 0] max(R.V, 0)^n, R = 2(N.L)N - L;
// no specular where the camera is at P (seen false).
vec3 caster_light(vec3 N, vec3 L, vec3 V, bool seen, vec3 kd, vec3 ks) {
    float n_dot_l = dot(N, L);
    vec3 color = vec3(0.0);
#if CASTER_DIFFUSE
    color += kd * max(n_dot_l, 0.0);
#endif
#if CASTER_SPECULAR
    if (seen && n_dot_l > EPS_COS) {  // [N.L > 0]: no highlight from behind
#if REFLECTION_BLINN
        color += ks * phong_factor(N, safe_normalize(L + V), u_ncoeff);  // (N.H)^n
#else
        color += ks * phong_factor(2.0 * n_dot_l * N - L, V, u_ncoeff);  // (R.V)^n
#endif
    }
#endif
    return color;
}

#ifdef NUM_DIRECTIONAL_LIGHTS
// The suns: L = -D at every point, fatt = 1, no distance test.
vec3 directional_light(vec3 P, vec3 N, vec3 kd, vec3 ks) {
    vec3 V;
    bool seen = view_vector(P, u_camera_position, V);
    vec3 total = vec3(0.0);
    for (int i = 0; i < NUM_DIRECTIONAL_LIGHTS; ++i) {
        vec3 L = -u_directional_direction[i];
        total += u_directional_intensity[i] * caster_light(N, L, V, seen, kd, ks);
    }
    return total;
}
#endif

#ifdef NUM_SPOT_LIGHTS
// clamp((cos(theta) - cos(outer)) / (cos(inner) - cos(outer)), 0, 1): 1 inside the inner
// cone, 0 outside the outer; inner == outer is a hard edge at the outer cone.
float cone_factor(float cos_theta, vec2 cos_cone) {
    float band = cos_cone.x - cos_cone.y;
    if (band <= 0.0) return cos_theta >= cos_cone.y ? 1.0 : 0.0;
    return clamp((cos_theta - cos_cone.y) / band, 0.0, 1.0);
}

// The spots: a point light's L and fatt(d), times the cone factor at cos(theta) = (-L).D.
vec3 spot_light(vec3 P, vec3 N, vec3 kd, vec3 ks) {
    vec3 V;
    bool seen = view_vector(P, u_camera_position, V);
    vec3 total = vec3(0.0);
    for (int i = 0; i < NUM_SPOT_LIGHTS; ++i) {
        vec3 L;
        float d;
        if (!light_vector(P, u_spot_position[i], L, d)) continue;  // a light at P adds nothing
        float cone = cone_factor(dot(-L, u_spot_direction[i]), u_spot_cos[i]);
        total += attenuation_factor(d) * cone * u_spot_intensity[i]
                 * caster_light(N, L, V, seen, kd, ks);
    }
    return total;
}
#endif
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
#ifdef LIGHT_CASTERS
#ifdef NUM_DIRECTIONAL_LIGHTS
    color += directional_light(P, N, kd, ks);
#endif
#ifdef NUM_SPOT_LIGHTS
    color += spot_light(P, N, kd, ks);
#endif
#endif
    return color;
}

// phong.frag's N at a fragment (SPEC section 6: N is renormalised at each pixel): the
// interpolated world normal is shorter than 1 inside a triangle; a zero one stays zero
vec3 fragment_normal(vec3 interpolated) {
    return safe_normalize(interpolated);
}
