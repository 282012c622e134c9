// instancing_fragment.glsl: an instanced draw's per-object values in the fragment stage.
// Put by glshade/gl/program.py ahead of an INSTANCED program's fragment shader, whose own
// declarations of these uniforms it leaves out: each becomes a global of the same name,
// set before the shader's main (renamed shaded_main) runs: from instancing_vertex.glsl's
// flat varyings (INSTANCED 1), or from the object's row of the table by the vertex
// prelude's row layout lines, which program.py puts here, each value read by texelFetch
// at the row's number, the one flat varying (INSTANCED 2; those the shader does not
// read are left out by the compiler).

#if INSTANCED == 2
uniform sampler2D u_instances;  // one row per object of the frame's instanced draws
flat in int vi_row;
#else
#if NUM_LIGHTS > 0
flat in vec3 vi_light_position[NUM_LIGHTS];
#endif
flat in vec3 vi_camera_position;
flat in vec2 vi_eps_ncoeff;  // eps_distance, ncoeff
flat in int vi_object_index;
flat in vec3 vi_ka;
flat in vec3 vi_kd;
flat in vec3 vi_ks;
#endif

mat4 u_clip_from_object;
mat4 u_world_from_object;
mat3 u_normal_from_object;
vec3 u_camera_position;
float u_eps_distance;
float u_ncoeff;
vec3 u_ka;
vec3 u_kd;
vec3 u_ks;
int u_object_index;
#if NUM_LIGHTS > 0
vec3 u_light_position[NUM_LIGHTS];
#endif

void shaded_main();

void main() {
#if INSTANCED == 2
#define TEXEL(i) texelFetch(u_instances, ivec2(i, vi_row), 0)
    // the row layout: instancing_vertex.glsl's
#undef TEXEL
#else
    u_camera_position = vi_camera_position;
    u_eps_distance = vi_eps_ncoeff.x;
    u_ncoeff = vi_eps_ncoeff.y;
    u_object_index = vi_object_index;
    u_ka = vi_ka;
    u_kd = vi_kd;
    u_ks = vi_ks;
#if NUM_LIGHTS > 0
    u_light_position = vi_light_position;
#endif
#endif
    shaded_main();
}

#define main shaded_main
