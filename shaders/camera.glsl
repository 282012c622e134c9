// camera.glsl: world (relative to the scene origin) to GL clip coordinates.
// The matrix is built in float64 by glshade/camera.py:clip_from_world and holds
// the intrinsics of SPEC section 2; clip w is the camera-space depth zc.

uniform mat4 u_clip_from_world;

vec4 clip_position(vec3 position_world) {
    return u_clip_from_world * vec4(position_world, 1.0);
}
