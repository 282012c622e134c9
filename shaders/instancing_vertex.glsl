// instancing_vertex.glsl: an instanced draw's per-object values (glshade/gl/instancing.py).
// Put by glshade/gl/program.py ahead of an INSTANCED program's vertex shader, whose own
// declarations of these uniforms it leaves out: each becomes a global of the same name,
// set here from the object's row of the RGBA32F table before the shader's main (renamed
// shaded_main) runs, so camera.glsl, lighting.glsl and the shader read what their
// uniforms would hold, bit for bit. The values the fragment stage reads go on as flat
// varyings (instancing_fragment.glsl).
//
// The lines between "row layout" and "end of the row layout" are the row's layout: one
// line per uniform, its texels in order. glshade/gl/instancing.py reads them (ROW_LAYOUT)
// to fill the table and program.py to leave out the uniforms' declarations, so a field
// is added here alone (and forwarded below where the fragment stage reads it).

uniform sampler2D u_instances;  // one row per object of the frame's instanced draws
// the object's row, per instance: a draw command's base instance plus gl_InstanceID
// (an instanced attribute, so it needs no shader extension)
in int in_instance_row;
// The row's first ROW_ATTRIBUTES texels (the matrices) come as instanced attributes over
// the same table, the others by texelFetch: each vertex fetches its object's values, and
// on llvmpipe's one-threaded vertex stage a texture fetch costs far more than an
// attribute. GL's least 16 attributes leave 4 for the mesh's own and in_instance_row.
#define ROW_ATTRIBUTES 11
in vec4 in_row[ROW_ATTRIBUTES];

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
    // texel i of the row (i a constant once loops are unrolled: one of the two is read)
#define TEXEL(i) ((i) < ROW_ATTRIBUTES ? in_row[min(i, ROW_ATTRIBUTES - 1)] : texelFetch(u_instances, ivec2(i, in_instance_row), 0))
    // row layout
    u_clip_from_object = mat4(TEXEL(0), TEXEL(1), TEXEL(2), TEXEL(3));
    u_world_from_object = mat4(TEXEL(4), TEXEL(5), TEXEL(6), TEXEL(7));
    u_normal_from_object = mat3(TEXEL(8).xyz, TEXEL(9).xyz, TEXEL(10).xyz);
    u_camera_position = TEXEL(11).xyz;
    u_eps_distance = TEXEL(11).w;
    u_ka = TEXEL(12).xyz;
    u_ncoeff = TEXEL(12).w;
    u_kd = TEXEL(13).xyz;
    u_object_index = int(TEXEL(13).w);
    u_ks = TEXEL(14).xyz;
#if NUM_LIGHTS > 0
    for (int i = 0; i < NUM_LIGHTS; ++i) {
        u_light_position[i] = TEXEL(15 + i).xyz;
    }
#endif
    // end of the row layout
#if NUM_LIGHTS > 0
    vi_light_position = u_light_position;
#endif
    vi_camera_position = u_camera_position;
    vi_eps_ncoeff = vec2(u_eps_distance, u_ncoeff);
    vi_object_index = u_object_index;
    vi_ka = u_ka;
    vi_kd = u_kd;
    vi_ks = u_ks;
    shaded_main();
}

#define main shaded_main
