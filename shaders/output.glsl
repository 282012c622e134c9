// output.glsl: one RGBA32F target; rgb is the unclamped colour, a the camera-space
// depth zc (> 0 on covered pixels, 0 on the background): colour, depth and coverage
// mask come back in one readback. Extra outputs are compiled only when asked for, each
// #define holding its attachment's location: OUTPUT_OBJECT_ID (the object's index,
// an integer target) and OUTPUT_NORMALS (the unit world-space normal shading used).

layout(location = 0) out vec4 out_color;
#ifdef OUTPUT_OBJECT_ID
uniform int u_object_index;
layout(location = OUTPUT_OBJECT_ID) out int out_object_id;
#endif
#ifdef OUTPUT_NORMALS
layout(location = OUTPUT_NORMALS) out vec4 out_normal;
#endif
#ifdef ORTHOGRAPHIC
uniform vec2 u_depth_from_window;  // SPEC section 15: zc = x + y * window z (clip w is 1)
#endif

void write_output(vec3 color) {
#ifndef ORTHOGRAPHIC
    out_color = vec4(color, 1.0 / gl_FragCoord.w);  // gl_FragCoord.w = 1 / zc
#endif
#ifdef ORTHOGRAPHIC
    out_color = vec4(color, u_depth_from_window.x + u_depth_from_window.y * gl_FragCoord.z);
#endif
#ifdef OUTPUT_OBJECT_ID
    out_object_id = u_object_index;  // the background is cleared to -1
#endif
}
