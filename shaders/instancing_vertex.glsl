// instancing_vertex.glsl: an instanced draw's per-object values (glshade/gl/instancing.py).
// Put by glshade/gl/program.py ahead of an INSTANCED program's vertex shader, whose own
// declarations of these uniforms it leaves out: each becomes a global of the same name,
// set here from row u_instance_first + gl_InstanceID of the RGBA32F table before the
// shader's main (renamed shaded_main) runs, so camera.glsl, lighting.glsl and the shader
// read what their uniforms would hold, bit for bit. The values the fragment stage reads
// go on as flat varyings (instancing_fragment.glsl). Texels of a row, in order:
//   0-3  clip_from_object's columns      4-7  world_from_object's columns
//   8-10 normal_from_object's (xyz)      11   camera position (xyz), eps_distance (w)
//   12   ka (xyz), ncoeff (w)            13   kd (xyz), the object's index (w)
//   14   ks (xyz)                        15.. the point lights' positions (xyz)

uniform sampler2D u_instances;  // one row per instance of the frame's instanced draws
uniform int u_instance_first;   // this draw's first row

mat4 u_clip_from_object;
mat4 u_world_from_object;
mat3 u_normal_from_object;
vec3 u_camera_position;
float u_eps_distance;
float u_ncoeff;
vec3 u_ka;
vec3 u_kd;
vec3 u_ks;
#if NUM_LIGHTS > 0
vec3 u_light_position[NUM_LIGHTS];
flat out vec3 vi_light_position[NUM_LIGHTS];
#endif
flat out vec3 vi_camera_position;
flat out vec4 vi_eps_ncoeff_index;  // eps_distance, ncoeff, the object's index
flat out vec3 vi_ka;
flat out vec3 vi_kd;
flat out vec3 vi_ks;

void shaded_main();

void main() {
    int row = u_instance_first + gl_InstanceID;
    vec4 t[15];
    for (int i = 0; i < 15; ++i) {
        t[i] = texelFetch(u_instances, ivec2(i, row), 0);
    }
    u_clip_from_object = mat4(t[0], t[1], t[2], t[3]);
    u_world_from_object = mat4(t[4], t[5], t[6], t[7]);
    u_normal_from_object = mat3(t[8].xyz, t[9].xyz, t[10].xyz);
    u_camera_position = t[11].xyz;
    u_eps_distance = t[11].w;
    u_ka = t[12].xyz;
    u_ncoeff = t[12].w;
    u_kd = t[13].xyz;
    u_ks = t[14].xyz;
#if NUM_LIGHTS > 0
    for (int i = 0; i < NUM_LIGHTS; ++i) {
        u_light_position[i] = texelFetch(u_instances, ivec2(15 + i, row), 0).xyz;
        vi_light_position[i] = u_light_position[i];
    }
#endif
    vi_camera_position = u_camera_position;
    vi_eps_ncoeff_index = vec4(u_eps_distance, u_ncoeff, t[13].w, 0.0);
    vi_ka = u_ka;
    vi_kd = u_kd;
    vi_ks = u_ks;
    shaded_main();
}

#define main shaded_main
