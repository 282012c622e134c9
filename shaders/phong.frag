#version 330 core
// Phong: SPEC section 4 per fragment, with the interpolated normal renormalised.
#include "lighting.glsl"
#ifdef SHADOWS
#include "shadow.glsl"
#endif
#include "interpolation.glsl"
#include "output.glsl"
#ifdef TEXTURED
#include "texture.glsl"
#endif

INTERPOLATION in vec3 v_position_world;
INTERPOLATION in vec3 v_normal_world;
#if LIGHTING_POINT_CENTROID
flat in vec3 v_centroid;
#endif
#if MATERIAL_PER_VERTEX
INTERPOLATION in vec3 v_ka;
INTERPOLATION in vec3 v_kd;
INTERPOLATION in vec3 v_ks;
#else
uniform vec3 u_ka;
uniform vec3 u_kd;
uniform vec3 u_ks;
#endif
#ifdef TEXTURED
smooth in vec2 v_uv;
#endif

void main() {
#if LIGHTING_POINT_CENTROID
    vec3 P = v_centroid;
#else
    vec3 P = FROM_VARYING(v_position_world);
#endif
#if MATERIAL_PER_VERTEX
    vec3 ka = FROM_VARYING(v_ka), kd = FROM_VARYING(v_kd), ks = FROM_VARYING(v_ks);
#else
    vec3 ka = u_ka, kd = u_kd, ks = u_ks;
#endif
#ifdef TEXTURED
    vec3 texels[TEXTURED];
    sample_maps(UV_FROM_VARYING(v_uv), texels);
#if TEXTURE_KA
    ka *= texels[TEXTURE_KA - 1];
#endif
#if TEXTURE_KD
    kd *= texels[TEXTURE_KD - 1];
#endif
#if TEXTURE_KS
    ks *= texels[TEXTURE_KS - 1];
#endif
#endif
    vec3 N = fragment_normal(FROM_VARYING(v_normal_world));
#ifdef SHADOWS
    shadow_lights(P, N);  // SPEC section 14: each casting light's I0 times its visibility at P
#endif
    write_output(phong_light(P, N, ka, kd, ks));
#ifdef OUTPUT_NORMALS
    out_normal = vec4(N, 0.0);
#endif
}
