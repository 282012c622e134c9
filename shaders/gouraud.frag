#version 330 core
// Gouraud (and flat): the interpolated vertex colour.
#include "interpolation.glsl"
#include "output.glsl"
#ifdef TEXTURED
#include "texture.glsl"
#endif

#ifdef TEXTURED
smooth in vec2 v_uv;
INTERPOLATION in vec3 v_ambient;
INTERPOLATION in vec3 v_diffuse;
INTERPOLATION in vec3 v_specular;
uniform vec3 u_ka;
uniform vec3 u_kd;
uniform vec3 u_ks;
#endif
#ifndef TEXTURED
INTERPOLATION in vec3 v_color;
#endif
#ifdef OUTPUT_NORMALS
INTERPOLATION in vec3 v_normal_world;
#endif

void main() {
#ifdef TEXTURED
    vec3 texels[TEXTURED];
    sample_maps(UV_FROM_VARYING(v_uv), texels);
    vec3 ka = vec3(1.0), kd = vec3(1.0), ks = vec3(1.0);  // untextured: in the sums
#if TEXTURE_KA
    ka = u_ka * texels[TEXTURE_KA - 1];
#endif
#if TEXTURE_KD
    kd = u_kd * texels[TEXTURE_KD - 1];
#endif
#if TEXTURE_KS
    ks = u_ks * texels[TEXTURE_KS - 1];
#endif
    write_output(ka * FROM_VARYING(v_ambient) + kd * FROM_VARYING(v_diffuse)
                 + ks * FROM_VARYING(v_specular));
#endif
#ifndef TEXTURED
    write_output(FROM_VARYING(v_color));
#endif
#ifdef OUTPUT_NORMALS
    vec3 n = FROM_VARYING(v_normal_world);  // lighting.glsl's safe_normalize, inlined
    out_normal = vec4(length(n) > 1e-6 ? n / length(n) : vec3(0.0), 0.0);
#endif
}
