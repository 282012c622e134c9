// output.glsl: one RGBA32F target; rgb is the unclamped colour, a the camera-space
// depth zc (> 0 on covered pixels, 0 on the background): colour, depth and coverage
// mask come back in one readback.

layout(location = 0) out vec4 out_color;

void write_output(vec3 color) {
    out_color = vec4(color, 1.0 / gl_FragCoord.w);  // gl_FragCoord.w = 1 / zc
}
