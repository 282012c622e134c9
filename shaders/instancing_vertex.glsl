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
flat out vec2 vi_eps_ncoeff;  // eps_distance, ncoeff
flat out int vi_object_index;
flat out vec3 vi_ka;
flat out vec3 vi_kd;
flat out vec3 vi_ks;

void shaded_main();

void main() {
    int row = u_instance_first + gl_InstanceID;
#define TEXEL(i) texelFetch(u_instances, ivec2(i, row), 0)
    u_clip_from_object = mat4(TEXEL(0), TEXEL(1), TEXEL(2), TEXEL(3));
    u_world_from_object = mat4(TEXEL(4), TEXEL(5), TEXEL(6), TEXEL(7));
    u_normal_from_object = mat3(TEXEL(8).xyz, TEXEL(9).xyz, TEXEL(10).xyz);
    vec4 camera_eps = TEXEL(11), ka_n = TEXEL(12), kd_index = TEXEL(13);
    u_camera_position = camera_eps.xyz;
    u_eps_distance = camera_eps.w;
    u_ka = ka_n.xyz;
    u_ncoeff = ka_n.w;
    u_kd = kd_index.xyz;
    u_ks = TEXEL(14).xyz;
#if NUM_LIGHTS > 0
    for (int i = 0; i < NUM_LIGHTS; ++i) {
        u_light_position[i] = texelFetch(u_instances, ivec2(15 + i, row), 0).xyz;
        vi_light_position[i] = u_light_position[i];
    }
#endif
    vi_camera_position = u_camera_position;
    vi_eps_ncoeff = vec2(u_eps_distance, u_ncoeff);
    vi_object_index = int(kd_index.w);
    vi_ka = u_ka;
    vi_kd = u_kd;
    vi_ks = u_ks;
    shaded_main();
}

#define main shaded_main
