// instancing_vertex.glsl: an instanced draw's per-object values (glshade/gl/instancing.py).
// Put by glshade/gl/program.py ahead of an INSTANCED program's vertex shader, whose own
// declarations of these uniforms it leaves out: each becomes a global of the same name,
// set here from the object's row of the RGBA32F table before the shader's main (renamed
// shaded_main) runs, so camera.glsl, lighting.glsl and the shader read what their
// uniforms would hold, bit for bit. The values the fragment stage reads go on as flat
// varyings (INSTANCED 1), or it reads them itself from the same row at the row's number,
// the one flat varying passed on (INSTANCED 2; instancing_fragment.glsl): flat varyings
// are stored per vertex and set up per triangle, fetches made per fragment, and the
// renderer takes the cheaper for the frame (glshade.gl.instancing.FRAGMENT_FETCHES).
//
// The lines between "row layout" and "end of the row layout" are the row's layout: one
// line per uniform, its texels in order. glshade/gl/instancing.py reads them (ROW_LAYOUT)
// to fill the table, program.py to leave out the uniforms' declarations and to put the
// same lines in instancing_fragment.glsl, so a field is added here alone.

// The row comes as instanced attributes over the table's buffer (in_row, its first
// ROW_ATTRIBUTES texels) as far as GL's least 16 attributes leave room beside the mesh's
// own and the row's number where one is read, the rest by texelFetch from the table's
// texture (on llvmpipe, all of the row as attributes measured within the noise of
// fetching part of it). An INSTANCED program reads no per-vertex material nor uv (program_key
// refuses them): the mesh's attributes are in_position, in_normal and, where the
// lighting point is the triangle's centroid (flat shading, the seed's), in_centroid.
#define VERTEX_ATTRIBUTES 16
#if LIGHTING_POINT_CENTROID
#define MESH_ATTRIBUTES 3
#else
#define MESH_ATTRIBUTES 2
#endif
// FIXED_TEXELS, the row's texels before the point lights', is defined by program.py from
// the row layout below (glshade.gl.instancing.FIXED_TEXELS)
#define ROW_TEXELS (FIXED_TEXELS + NUM_LIGHTS)
#if INSTANCED == 1 && ROW_TEXELS <= VERTEX_ATTRIBUTES - MESH_ATTRIBUTES
#define ROW_ATTRIBUTES ROW_TEXELS  // the whole row: no fetch, no row number
#elif ROW_TEXELS <= VERTEX_ATTRIBUTES - MESH_ATTRIBUTES - 1
#define ROW_ATTRIBUTES ROW_TEXELS
#define ROW_NUMBER 1
#else
#define ROW_ATTRIBUTES (VERTEX_ATTRIBUTES - MESH_ATTRIBUTES - 1)
#define ROW_NUMBER 1
#endif
#ifdef ROW_NUMBER
uniform sampler2D u_instances;  // one row per object of the frame's instanced draws
// the object's row, per instance: a draw command's base instance plus gl_InstanceID
// (an instanced attribute, so it needs no shader extension)
in int in_instance_row;
#endif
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
#endif
#if INSTANCED == 2
flat out int vi_row;  // the fragment stage fetches its values at it
#else
#if NUM_LIGHTS > 0
flat out vec3 vi_light_position[NUM_LIGHTS];
#endif
flat out vec3 vi_camera_position;
flat out vec2 vi_eps_ncoeff;  // eps_distance, ncoeff
flat out int vi_object_index;
flat out vec3 vi_ka;
flat out vec3 vi_kd;
flat out vec3 vi_ks;
#endif

void shaded_main();

void main() {
    // texel i of the row (i a constant once loops are unrolled: one of the two is read;
    // what the shader does not read is neither fetched nor an active attribute)
#ifdef ROW_NUMBER
#define TEXEL(i) ((i) < ROW_ATTRIBUTES ? in_row[min(i, ROW_ATTRIBUTES - 1)] : texelFetch(u_instances, ivec2(i, in_instance_row), 0))
#else
#define TEXEL(i) in_row[i]
#endif
    // Packed so that all but the point lights fit as attributes: world_from_object is
    // affine, its 3 rows held (its 4th, 0 0 0 1, is the identity's, which mat4 of a
    // mat4x3 fills in: exact), and normal_from_object's columns' spare w hold the camera.
    // row layout
    u_clip_from_object = mat4(TEXEL(0), TEXEL(1), TEXEL(2), TEXEL(3));
    u_world_from_object = mat4(transpose(mat3x4(TEXEL(4), TEXEL(5), TEXEL(6))));
    u_normal_from_object = mat3(TEXEL(7).xyz, TEXEL(8).xyz, TEXEL(9).xyz);
    u_camera_position = vec3(TEXEL(7).w, TEXEL(8).w, TEXEL(9).w);
    u_ka = TEXEL(10).xyz;
    u_ncoeff = TEXEL(10).w;
    u_kd = TEXEL(11).xyz;
    u_object_index = int(TEXEL(11).w);
    u_ks = TEXEL(12).xyz;
    u_eps_distance = TEXEL(12).w;
#if NUM_LIGHTS > 0
    for (int i = 0; i < NUM_LIGHTS; ++i) {
        u_light_position[i] = TEXEL(13 + i).xyz;
    }
#endif
    // end of the row layout
#undef TEXEL
#if INSTANCED == 2
    vi_row = in_instance_row;
#else
#if NUM_LIGHTS > 0
    vi_light_position = u_light_position;
#endif
    vi_camera_position = u_camera_position;
    vi_eps_ncoeff = vec2(u_eps_distance, u_ncoeff);
    vi_object_index = u_object_index;
    vi_ka = u_ka;
    vi_kd = u_kd;
    vi_ks = u_ks;
#endif
    shaded_main();
}

#define main shaded_main
