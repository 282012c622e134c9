// camera.glsl: an object's vertex buffers to world space and to GL clip coordinates.
// The matrices are built in float64 by glshade/prepare.py:prepare_frame. Buffers hold
// positions relative to the mesh's own centre; world space here is the world moved so
// that the object's posed centre is at 0 (the camera and the lights come relative to it
// too, so float32 keeps its precision far from the scene's origin, and lighting, which
// takes only differences, is unchanged); the clip matrix holds the intrinsics of
// SPEC section 2 and clip w is the camera-space depth zc. For one mesh at the identity
// pose both model matrices are identities and the clip matrix is the scene's.

uniform mat4 u_clip_from_object;    // buffer coordinates -> clip
uniform mat4 u_world_from_object;   // buffer coordinates -> world (the pose, SPEC section 8)
uniform mat3 u_normal_from_object;  // normals -> world: the rotation, or its inverse transpose

vec4 clip_position(vec3 position_object) {
    return u_clip_from_object * vec4(position_object, 1.0);
}

vec3 world_position(vec3 position_object) {
    return (u_world_from_object * vec4(position_object, 1.0)).xyz;
}

vec3 world_normal(vec3 normal_object) {
    return u_normal_from_object * normal_object;
}
