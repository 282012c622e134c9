// shadow.glsl: SPEC section 14's shadow-map lookup, included after lighting.glsl when some
// light casts. glshade/reference/shadow.py mirrors it function by function; the tiles'
// matrices come from glshade/shadows.py.
//
// Specialised by the program's #defines:
//   NUM_SHADOW_TILES   the frame's tiles: one per sun and spot that casts, six per point light
//   SHADOW_KERNEL      the percentage-closer filter's width in texels, odd (1: hard)
//   SHADOW_SIZE        texels a side of every tile
//   SHADOW_SLOPE_MAX   the receiver's depth step per texel where the bias stops growing
//                      (glshade.shadows.SLOPE_MAX)

uniform sampler2D u_shadow_atlas;  // R32F, the tiles side by side: the least light depth per texel
uniform mat4 u_shadow_texel_from_world[NUM_SHADOW_TILES];  // [P, 1] -> (x w, y w, depth, w)
uniform vec2 u_shadow_texel_size[NUM_SHADOW_TILES];  // a texel's side at light depth z: x + y z
uniform ivec2 u_shadow_tile_origin[NUM_SHADOW_TILES];  // the tile's first texel in the atlas
uniform vec2 u_shadow_bias;  // the depth bias and the normal offset, in texels
#if NUM_LIGHTS > 0
uniform int u_light_shadow[NUM_LIGHTS];  // each light's first of six tiles; -1: casts none
#endif
#ifdef NUM_DIRECTIONAL_LIGHTS
uniform int u_directional_shadow[NUM_DIRECTIONAL_LIGHTS];  // each sun's tile; -1: none
#endif
#ifdef NUM_SPOT_LIGHTS
uniform int u_spot_shadow[NUM_SPOT_LIGHTS];  // each spot's tile; -1: none
#endif

const int SHADOW_RADIUS = (SHADOW_KERNEL - 1) / 2;

// How much the depth of the plane through P with normal N changes per texel of the tile,
// in texels' sides, summed over the tile's x and y: |N_x| + |N_y| over |N.r|, N in the
// tile's frame and r = (x, y, 1) the texel's ray at st (for a sun, whose rays are
// parallel, r = (0, 0, 1)); at most SHADOW_SLOPE_MAX.
float receiver_slope(mat4 T, vec3 N, vec2 st, float ray_step) {
    vec3 z_axis = vec3(T[0][2], T[1][2], T[2][2]);  // the depth row: the tile's unit axis
    vec3 row_x = vec3(T[0][0], T[1][0], T[2][0]);
    vec3 row_y = vec3(T[0][1], T[1][1], T[2][1]);
    vec3 Nv = vec3(dot(N, normalize(row_x - dot(row_x, z_axis) * z_axis)),
                   dot(N, normalize(row_y - dot(row_y, z_axis) * z_axis)), dot(N, z_axis));
    vec3 r = vec3((st - 0.5 * float(SHADOW_SIZE)) * ray_step, 1.0);
    float across = abs(Nv.x) + abs(Nv.y);
    float facing = abs(dot(Nv, r));
    return across < SHADOW_SLOPE_MAX * facing ? across / facing : SHADOW_SLOPE_MAX;
}

// The fraction of the k x k texels around P's (P moved along N by the normal offset) whose
// stored depth is no nearer the light than P's depth less the bias, which grows with the
// receiver's slope over the kernel's reach. Texels past a map's edge see nothing that
// casts (lit), except on a cube's faces, which clamp.
float tile_visibility(int tile, vec3 P, vec3 N, bool cube) {
    mat4 T = u_shadow_texel_from_world[tile];
    vec2 size = u_shadow_texel_size[tile];
    float texel = size.x + size.y * (T * vec4(P, 1.0)).z;  // world units at P
    vec4 h = T * vec4(P + N * (u_shadow_bias.y * texel), 1.0);
    if (h.w <= 0.0) return 1.0;  // behind a perspective map's light
    float reach = float(SHADOW_SIZE + SHADOW_KERNEL);
    vec2 st = clamp(h.xy / h.w, vec2(-reach), vec2(reach));  // no int overflow below
    float slope = receiver_slope(T, N, st, size.y);
    float bias = u_shadow_bias.x * texel * (1.0 + 0.5 * float(SHADOW_KERNEL + 1) * slope);
    float depth = h.z - bias;
    ivec2 centre = ivec2(floor(st));
    ivec2 origin = u_shadow_tile_origin[tile];
    float lit = 0.0;
    for (int dy = -SHADOW_RADIUS; dy <= SHADOW_RADIUS; ++dy) {
        for (int dx = -SHADOW_RADIUS; dx <= SHADOW_RADIUS; ++dx) {
            ivec2 t = centre + ivec2(dx, dy);
            ivec2 edge = clamp(t, ivec2(0), ivec2(SHADOW_SIZE - 1));
            float stored = texelFetch(u_shadow_atlas, origin + edge, 0).r;
            bool past = !cube && any(notEqual(t, edge));  // nothing past a map's edge casts
            lit += (past || depth <= stored) ? 1.0 : 0.0;
        }
    }
    return lit / float(SHADOW_KERNEL * SHADOW_KERNEL);
}

// The cube face (+x, -x, +y, -y, +z, -z) that sees v = P - S: its largest component,
// ties to the earlier axis.
int cube_face(vec3 v) {
    vec3 a = abs(v);
    if (a.x >= a.y && a.x >= a.z) return v.x >= 0.0 ? 0 : 1;
    if (a.y >= a.z) return v.y >= 0.0 ? 2 : 3;
    return v.z >= 0.0 ? 4 : 5;
}

// Each light's intensity at P: I0 times its visibility there. A light that casts none,
// one at P, one behind the surface (N.L <= EPS_COS) or a spot's outside its outer cone
// adds nothing a shadow could take away (SPEC section 4, 13): it is not looked up, and
// its visibility is 1. Called once per lit point, before any light function.
void shadow_lights(vec3 P, vec3 N) {
    vec3 L;
    float d;
#if NUM_LIGHTS > 0
    for (int i = 0; i < NUM_LIGHTS; ++i) {
        float vis = 1.0;
        int first = u_light_shadow[i];
        if (first >= 0 && light_vector(P, u_light_position[i], L, d) && dot(N, L) > EPS_COS)
            vis = tile_visibility(first + cube_face(P - u_light_position[i]), P, N, true);
        u_light_intensity[i] = u_light_intensity_unshadowed[i] * vis;
    }
#endif
#ifdef NUM_DIRECTIONAL_LIGHTS
    for (int i = 0; i < NUM_DIRECTIONAL_LIGHTS; ++i) {
        int tile = u_directional_shadow[i];
        vec3 L_sun = -u_directional_direction[i];
        float vis = tile >= 0 && dot(N, L_sun) > EPS_COS ? tile_visibility(tile, P, N, false) : 1.0;
        u_directional_intensity[i] = u_directional_intensity_unshadowed[i] * vis;
    }
#endif
#ifdef NUM_SPOT_LIGHTS
    for (int i = 0; i < NUM_SPOT_LIGHTS; ++i) {
        float vis = 1.0;
        int tile = u_spot_shadow[i];
        if (tile >= 0 && light_vector(P, u_spot_position[i], L, d) && dot(N, L) > EPS_COS
            && dot(-L, u_spot_direction[i]) >= u_spot_cos[i].y)
            vis = tile_visibility(tile, P, N, false);
        u_spot_intensity[i] = u_spot_intensity_unshadowed[i] * vis;
    }
#endif
}
