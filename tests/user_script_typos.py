"""A user's program with misspelt render options: mypy --strict must reject each marked
line (tests/test_packaging.py, .ci/run), as the typed options promise. Never run: the
calls are in a function that nothing calls (pytest's doctest collection imports it)."""

from __future__ import annotations

import glshade


def main(scene: glshade.Scene) -> None:
    glshade.render(scene, shadng="phong")  # error: a misspelt keyword
    glshade.RenderOptions(shading="phongg")  # error: a value not among the choices
    glshade.render_reference(scene, preset="seed_approx")  # error: '-', not '_'
    glshade.Renderer().render_uint8(scene, samples=3)  # error: 1, 2, 4, 8 or 16
    glshade.render(scene, shading="gouraud", attenuation="inverse_square")  # fine
