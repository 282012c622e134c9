#version 330 core
// Gouraud (and flat): SPEC section 4 at each vertex, colours interpolated.
// Flat shading feeds face normals and INTERPOLATION flat; the seed preset feeds the
// triangle centroid as the lighting point (LIGHTING_POINT_CENTROID).
#include "camera.glsl"
#include "lighting.glsl"
#ifdef SHADOWS
#include "shadow.glsl"
#endif
#include "interpolation.glsl"

in vec3 in_position;  // object space, relative to the mesh's centre
in vec3 in_normal;    // object space, unit or zero
#if LIGHTING_POINT_CENTROID
in vec3 in_centroid;  // object space: the triangle's centroid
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

#ifdef TEXTURED
// SPEC section 9: each term's light sum per vertex; the fragment multiplies a textured term's
// sum by its coefficient (an untextured term's coefficient is in its sum already)
in vec2 in_uv;
smooth out vec2 v_uv;  // sampled per fragment, flat shading included
INTERPOLATION out vec3 v_ambient;
INTERPOLATION out vec3 v_diffuse;
INTERPOLATION out vec3 v_specular;
#endif
#ifndef TEXTURED
INTERPOLATION out vec3 v_color;
#endif
#ifdef OUTPUT_NORMALS
INTERPOLATION out vec3 v_normal_world;
#endif

void main() {
    gl_Position = clip_position(in_position);
#if LIGHTING_POINT_CENTROID
    vec3 P = world_position(in_centroid);
#else
    vec3 P = world_position(in_position);
#endif
    vec3 N = safe_normalize(world_normal(in_normal));
#ifdef SHADOWS
    shadow_lights(P, N);  // SPEC section 14: each casting light's I0 times its visibility at P
#endif
#ifdef TEXTURED
    v_uv = UV_TO_VARYING(in_uv);
    vec3 one = vec3(1.0);  // a textured term's sum: its coefficient comes per fragment
    vec3 ambient = vec3(0.0), diffuse = vec3(0.0), specular = vec3(0.0);
#if TERM_AMBIENT
    ambient = ambient_light(TEXTURE_KA > 0 ? one : in_ka, u_ambient_intensity);
#endif
#if TERM_DIFFUSE
    diffuse = diffuse_light(P, N, TEXTURE_KD > 0 ? one : in_kd,
                            u_light_position, u_light_intensity);
#endif
#if TERM_SPECULAR
    specular = specular_light(P, N, u_camera_position, TEXTURE_KS > 0 ? one : in_ks, u_ncoeff,
                              u_light_position, u_light_intensity);
#endif
#ifdef LIGHT_CASTERS
    vec3 zero = vec3(0.0);  // the casters' diffuse and specular sums apart
#ifdef NUM_DIRECTIONAL_LIGHTS
    diffuse += directional_light(P, N, TEXTURE_KD > 0 ? one : in_kd, zero);
    specular += directional_light(P, N, zero, TEXTURE_KS > 0 ? one : in_ks);
#endif
#ifdef NUM_SPOT_LIGHTS
    diffuse += spot_light(P, N, TEXTURE_KD > 0 ? one : in_kd, zero);
    specular += spot_light(P, N, zero, TEXTURE_KS > 0 ? one : in_ks);
#endif
#endif
    v_ambient = TO_VARYING(ambient);
    v_diffuse = TO_VARYING(diffuse);
    v_specular = TO_VARYING(specular);
#endif
#ifndef TEXTURED
    v_color = TO_VARYING(phong_light(P, N, in_ka, in_kd, in_ks));
#endif
#ifdef OUTPUT_NORMALS
    v_normal_world = TO_VARYING(N);
#endif
}
