// interpolation.glsl: how varyings cross the triangle (SPEC section 6).
//   INTERPOLATION   smooth (perspective-correct) or flat (flat shading)
//   SCREEN_SPACE    1: screen-space linear interpolation (the seed's scanline fill)
// Screen-space interpolation is built from perspective-correct interpolation: a*w
// interpolated perspective-correctly, times gl_FragCoord.w = 1/w, is a interpolated
// linearly in screen space. GLSL's noperspective would say it directly, but Mesa 22.3's
// llvmpipe returns NaN for noperspective varyings of triangles it clips.
#if SCREEN_SPACE
#define TO_VARYING(a) ((a) * gl_Position.w)
#define FROM_VARYING(a) ((a) * gl_FragCoord.w)
#else
#define TO_VARYING(a) (a)
#define FROM_VARYING(a) (a)
#endif
#ifdef TEXTURED
// Texture coordinates (textured programs only) interpolate like every other attribute,
// under flat shading too, whose colour is flat but whose (u, v) are not (SPEC section 9).
#if UV_SCREEN_SPACE
#define UV_TO_VARYING(a) ((a) * gl_Position.w)
#define UV_FROM_VARYING(a) ((a) * gl_FragCoord.w)
#else
#define UV_TO_VARYING(a) (a)
#define UV_FROM_VARYING(a) (a)
#endif
#endif
