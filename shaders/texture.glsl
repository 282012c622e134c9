// texture.glsl: textured coefficients (SPEC section 9), compiled only for a textured
// material: TEXTURED is the number of its distinct textures (1 to 3), and TEXTURE_KA,
// TEXTURE_KD, TEXTURE_KS say which one each coefficient takes (1 + its index; 0: none).
// A textured coefficient is its factor (u_ka, u_kd, u_ks) times its texture at the
// interpolated (u, v), each texture sampled once: float32 texels, bilinear, no mipmaps,
// repeat or clamp wrapping (set on the texture objects by glshade/gl/renderer.py).
#ifdef TEXTURED
uniform sampler2D u_map0;
#if TEXTURED > 1
uniform sampler2D u_map1;
#endif
#if TEXTURED > 2
uniform sampler2D u_map2;
#endif

void sample_maps(vec2 uv, out vec3 texels[TEXTURED]) {
    texels[0] = texture(u_map0, uv).rgb;
#if TEXTURED > 1
    texels[1] = texture(u_map1, uv).rgb;
#endif
#if TEXTURED > 2
    texels[2] = texture(u_map2, uv).rgb;
#endif
}
#endif
