#version 330 core
// seed.vert: the seed's own program (SPEC section 6), one instance per triangle in the
// painter's order (farthest first; instances are drawn in order, no depth test). Each
// instance is its triangle's pixel box; seed.frag decides, by the program's scanline
// rule, which of the box's pixels the triangle writes and with what.
//   SHADING_PHONG 1: seed.frag interpolates normal, ka, kd, ks and lights each pixel
//                 0: Gouraud, the corner colours lit here, interpolated there
//   N_LIGHTS      point lights
//   TABLE_WIDTH   texels per row of the tables (glshade.gl.seed)
#include "seed_common.glsl"

uniform vec2 u_size;  // image columns, rows

flat out int v_tri;
#if !SHADING_PHONG
flat out vec3 v_color[3];  // per sorted corner
#endif

void main() {
    int tri = gl_InstanceID;
    v_tri = tri;
    ivec3 y = corner_y(tri);
    ivec3 x = corner_x(tri);
    // the box in pixel edges: 1-based index i is the pixel [i - 1, i)
    int corner = gl_VertexID;  // triangle strip: (lo, lo) (hi, lo) (lo, hi) (hi, hi)
    float col = float((corner & 1) == 1 ? y.z : y.x - 1);  // y sorted: y.x least
    float row = float((corner & 2) == 2 ? max(x.x, max(x.y, x.z)) : min(x.x, min(x.y, x.z)) - 1);
    gl_Position = vec4(2.0 * col / u_size.x - 1.0, 1.0 - 2.0 * row / u_size.y, 0.0, 1.0);
#if !SHADING_PHONG
    vec4 pc = centroid_ncoeff(tri);
    for (int k = 0; k < 3; ++k) {
        v_color[k] = seed_light(corner_value(tri, k, 0), corner_value(tri, k, 1),
                                corner_value(tri, k, 2), corner_value(tri, k, 3), pc.xyz, pc.w);
    }
#endif
}
