#version 330 core
// The depth pass's fragments: blended with MIN into the R32F atlas, so each texel keeps
// the least light depth of the surfaces covering its centre (SPEC section 14), whatever
// the draw order: no depth buffer, the same rule the reference's maps follow.

smooth in float v_light_depth;
out float out_light_depth;

void main() {
    out_light_depth = v_light_depth;
}
