#version 330 core
// The coverage pass's fragments: the object's bit, ORed (GL_COLOR_LOGIC_OP) into the red of
// an RGBA32UI target with no depth test, so each pixel holds the bits of every object covering it.

uniform uint u_bit;
out uvec4 out_bits;

void main() {
    out_bits = uvec4(u_bit, 0u, 0u, 0u);
}
