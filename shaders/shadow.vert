#version 330 core
// The shadow maps' depth pass (SPEC section 14): an object's triangles as a light sees
// them, each fragment carrying its light depth (glshade/shadows.py's tiles).

in vec3 in_position;  // object space, relative to the mesh's centre
uniform mat4 u_shadow_clip_from_object;  // the tile's clip coordinates
uniform vec4 u_shadow_depth_from_object;  // the light depth of [position, 1]

smooth out float v_light_depth;  // affine in position: exact at each texel centre's surface point

void main() {
    gl_Position = u_shadow_clip_from_object * vec4(in_position, 1.0);
    v_light_depth = dot(u_shadow_depth_from_object, vec4(in_position, 1.0));
}
