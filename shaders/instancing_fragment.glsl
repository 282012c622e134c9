// instancing_fragment.glsl: an instanced draw's per-object values in the fragment stage.
// Put by glshade/gl/program.py ahead of an INSTANCED program's fragment shader, whose own
// declarations of these uniforms it leaves out: each becomes a global of the same name,
// set from the object's row of the table before the shader's main (renamed shaded_main)
// runs, by instancing_vertex.glsl's row layout lines, which program.py puts here: each
// value read by texelFetch at the row's number (the one flat varying), those the shader
// does not read left out by the compiler.

uniform sampler2D u_instances;  // one row per object of the frame's instanced draws
flat in int vi_row;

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
#define TEXEL(i) texelFetch(u_instances, ivec2(i, vi_row), 0)
    // the row layout: instancing_vertex.glsl's
#undef TEXEL
    shaded_main();
}

#define main shaded_main
