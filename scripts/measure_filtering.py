"""Measure the GL rasteriser's bilinear texture filtering against candidate models.

A full-viewport probe shader samples a texture at texture coordinates that are exact in
float32 (dyadic numbers built from gl_FragCoord), so what comes back is the filter
alone, with no attribute interpolation in between. For 8-bit RGBA textures and the
float32 RGBA textures glshade uploads it prints:

- texel centres: where a one-texel impulse is sampled at its full value;
- sub-texel weight precision: how many distinct weights a sweep of 4096 positions per
  texel gives, and which rounding of the weight (to 2^-bits texel, or none: float) and
  of the result (to 1/255, or none) matches;
- wrap: repeat and clamp-to-edge against index-modulo and edge-clamp models, at
  coordinates from -3 to 4 and near 100;
- a random 2D texture at random coordinates against glshade.reference.texture.sample.

    python scripts/measure_filtering.py [--platform egl]
"""

from __future__ import annotations

import argparse

import moderngl
import numpy as np

import glshade
from glshade.reference import texture as reference_texture

VERTEX = """#version 330 core
in vec2 in_position;
void main() { gl_Position = vec4(in_position, 0.0, 1.0); }
"""
FRAGMENT = """#version 330 core
uniform sampler2D u_map;
uniform vec2 u_origin;  // uv at pixel (0, 0)
uniform vec2 u_step;    // uv per pixel
out vec4 out_color;
void main() {
    vec2 uv = u_origin + (gl_FragCoord.xy - 0.5) * u_step;  // exact: dyadic numbers
    out_color = vec4(texture(u_map, uv).rgb, 0.0);
}
"""
SWEEP = 4096  # positions per texel


class Probe:
    """Samples a texture at a grid of float32-exact coordinates on one GL context."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.program = ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
        quad = np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype="f4")
        self.vbo = ctx.buffer(quad.tobytes())
        self.vao = ctx.vertex_array(self.program, [(self.vbo, "2f", "in_position")])

    def sample(
        self,
        texels: np.ndarray,
        eight_bit: bool,
        wrap: str,
        origin: tuple[float, float],
        step: tuple[float, float],
        size: tuple[int, int],
    ) -> np.ndarray:
        """(rows, cols, 3) float samples; texels (H, W, 3) in [0, 1], row 0 = v's bottom."""
        rows, cols = texels.shape[:2]
        data = np.concatenate([texels, np.ones((rows, cols, 1))], axis=2)
        if eight_bit:
            raw = np.rint(data * 255).astype(np.uint8).tobytes()
            texture = self.ctx.texture((cols, rows), 4, raw, dtype="f1")
        else:
            texture = self.ctx.texture(
                (cols, rows), 4, data.astype(np.float32).tobytes(), dtype="f4"
            )
        texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
        texture.repeat_x = texture.repeat_y = wrap == "repeat"
        out_rows, out_cols = size
        target = self.ctx.renderbuffer((out_cols, out_rows), components=4, dtype="f4")
        fbo = self.ctx.framebuffer(color_attachments=[target])
        fbo.use()
        self.ctx.viewport = (0, 0, out_cols, out_rows)
        texture.use(0)
        self.program["u_map"].value = 0
        self.program["u_origin"].value = origin
        self.program["u_step"].value = step
        self.vao.render(moderngl.TRIANGLE_STRIP)
        out = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32)
        fbo.release()
        target.release()
        texture.release()
        return out.reshape(out_rows, out_cols, 4)[:, :, :3].astype(np.float64)

    def release(self) -> None:
        self.vao.release()
        self.vbo.release()
        self.program.release()


def model_1d(
    texels: np.ndarray, u: np.ndarray, wrap: str, bits: int | None, eight_bit: bool = False
) -> np.ndarray:
    """Bilinear along u of a one-row texture (W, 3) under the reference's model; bits:
    weights rounded to 2^-bits texel; eight_bit: 8-bit texels and the result rounded to
    the nearest 1/255, halves up (exact in float64: the weights are dyadic)."""
    width = len(texels)
    scale = 255.0 if eight_bit else 1.0
    texels = np.rint(texels * 255.0) if eight_bit else texels  # the texels as stored
    i0, w = reference_texture.texel_weights(u, width, bits)
    a = texels[reference_texture.wrap_index(i0, width, wrap)]
    b = texels[reference_texture.wrap_index(i0 + 1, width, wrap)]
    value = a * (1.0 - w[:, None]) + b * w[:, None]
    return (np.floor(value + 0.5) if eight_bit else value) / scale


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--platform", default=None)
    args = parser.parse_args()
    renderer = glshade.Renderer(platform=args.platform)
    renderer.make_current()
    probe = Probe(renderer.ctx)
    print(f"GL: {renderer.ctx.info['GL_RENDERER']} ({renderer.platform})")
    width = 8
    impulse = np.zeros((1, width, 3))
    impulse[0, 3, 0] = 1.0  # red: a one-texel impulse at texel 3
    impulse[0, :, 1:] = np.random.default_rng(1).random((width, 2))  # green, blue: random
    step = 1.0 / (width * SWEEP)
    n = 3 * SWEEP  # u from 2/W to 5/W: the impulse's whole footprint and beyond
    u = 2.0 / width + np.arange(n) * step
    for eight_bit in (True, False):
        name = "RGBA8 (8-bit unorm)" if eight_bit else "RGBA32F (float32, glshade's)"
        got = probe.sample(impulse, eight_bit, "repeat", (2.0 / width, 0.5), (step, 0.0), (1, n))[0]
        peak = u[np.argmax(got[:, 0])] * width
        weights = got[:, 0]
        rising = weights[SWEEP // 2 : 3 * SWEEP // 2]  # u*W in [2.5, 3.5): texel 3's weight
        levels = len(np.unique(np.round(rising, 7)))
        print(f"\n{name}")
        print(f"  texel centre: the impulse at texel 3 peaks at u * W = {peak:.6f} (3.5 = centre)")
        print(f"  distinct weights over one texel ({SWEEP} positions, 0 to 1): {levels}")
        print(f"  {'weight rounded to':>18} {'max |GL - model|':>17} {'result to 1/255':>16}")
        for bits in (4, 6, 7, 8, 9, 12, 16, None):
            err = [
                np.abs(got - model_1d(impulse[0], u, "repeat", bits, e8)).max()
                for e8 in (False, True)
            ]
            label = "float (no grid)" if bits is None else f"2^-{bits} texel"
            print(f"  {label:>18} {err[0]:17.3g} {err[1]:16.3g}")
        quantised = np.abs(got * 255 - np.rint(got * 255)).max()
        print(f"  results on the 1/255 grid: max distance {quantised / 255:.3g}")
        # wrap
        wide = 7 * width * 64  # u from -3 to 4, 64 positions a texel
        uw = -3.0 + np.arange(wide) / (width * 64)
        far = 100.0 + np.arange(width * 64) / (width * 64)  # around u = 100
        print(f"  {'wrap':>8} {'u range':>12} {'vs modulo':>11} {'vs clamp':>11}")
        for wrap in ("repeat", "clamp"):
            for origin, us in ((-3.0, uw), (100.0, far)):
                g = probe.sample(
                    impulse, eight_bit, wrap, (origin, 0.5), (1 / (width * 64), 0.0), (1, len(us))
                )[0]
                bits = 8 if eight_bit else None
                e_rep = np.abs(g - model_1d(impulse[0], us, "repeat", bits, eight_bit)).max()
                e_clamp = np.abs(g - model_1d(impulse[0], us, "clamp", bits, eight_bit)).max()
                span = f"[{us[0]:g}, {us[-1]:.2f}]"
                print(f"  {wrap:>8} {span:>12} {e_rep:11.3g} {e_clamp:11.3g}")
    # 2D: a random texture at random float32-exact coordinates, against the reference
    rng = np.random.default_rng(0)
    texels = rng.random((13, 17, 3))
    rows, cols = 64, 64
    origin, step2 = (-1.25, -0.75), (3.0 / 256, 5.0 / 512)
    got = probe.sample(texels, False, "repeat", origin, step2, (rows, cols))
    jj, ii = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    uv = np.stack([origin[0] + ii * step2[0], origin[1] + jj * step2[1]], -1).reshape(-1, 2)
    texture = glshade.Texture(texels[::-1].astype(np.float32))  # glshade's row 0 is the top
    want = reference_texture.sample(texture, uv).reshape(rows, cols, 3)
    print(
        "\n2D, RGBA32F 17 x 13 random texels, repeat, 4096 coordinates in [-1.25, 1.5] x "
        f"[-0.75, 1.87]: max |GL - glshade.reference.texture.sample| = "
        f"{np.abs(got - want).max():.3g}"
    )
    probe.release()
    renderer.release()


if __name__ == "__main__":
    main()
