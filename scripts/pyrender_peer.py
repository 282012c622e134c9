"""glshade scenes in pyrender, an independent renderer (for scripts/bench_peers.py and
tests/test_pyrender.py). pyrender is a peer here, not a dependency of glshade.

The same mesh, vertex colours (kd) and one point light; an IntrinsicsCamera with the
scene camera's fx, fy, cx, cy, whose projection maps camera space to the same pixel
coordinates as SPEC section 2. pyrender always renders with 4x MSAA and its own
metallic-roughness shading, so colours are not comparable; geometry (coverage, depth) is.
"""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np  # noqa: E402

import glshade  # noqa: E402
from glshade import camera as cam  # noqa: E402


def pyrender_scene(scene: glshade.Scene):
    """(pyrender.Scene, near, far) for a glshade Scene."""
    import pyrender
    import trimesh

    mesh = scene.mesh
    kd = np.broadcast_to(mesh.material.kd, mesh.vertices.shape)
    colors = np.concatenate([np.clip(kd, 0, 1) * 255, np.full((len(kd), 1), 255)], 1)
    tm = trimesh.Trimesh(
        mesh.vertices, mesh.faces, vertex_colors=colors.astype(np.uint8), process=False
    )
    near, far = cam.near_far(scene.camera, mesh.bounds)
    ps = pyrender.Scene(bg_color=[*scene.bC.tolist(), 1.0], ambient_light=scene.Ia.tolist())
    ps.add(pyrender.Mesh.from_trimesh(tm, smooth=True))
    c = scene.camera
    ps.add(
        pyrender.IntrinsicsCamera(c.fx, c.fy, c.cx, c.cy, znear=near, zfar=far), pose=c.gl_pose()
    )
    for light in scene.lights:
        lp = np.eye(4)
        lp[:3, 3] = light.position
        ps.add(pyrender.PointLight(color=np.clip(light.intensity, 0, 1), intensity=50.0), pose=lp)
    return ps, near, far


class PyrenderPeer:
    """One pyrender OffscreenRenderer (EGL) per resolution, reused across frames.

    multisample=False makes pyrender draw one sample per pixel, for comparing geometry:
    pyrender hard-codes 4x MSAA, and its depth then comes from one sample off the pixel
    centre (measured: 1e-3 relative depth difference on a sphere, 3e-2 at worst). The
    patch, in place until release(), asks pyrender's multisample renderbuffers for 0
    samples, which GL treats as one.
    """

    def __init__(self, multisample: bool = True) -> None:
        from OpenGL import GL
        from pyrender import renderer as module

        self._renderers: dict[tuple[int, int], object] = {}
        self._module, self._original = module, GL.glRenderbufferStorageMultisample
        if not multisample:

            def one_sample(target, samples, fmt, width, height):  # noqa: ARG001
                self._original(target, 0, fmt, width, height)

            module.glRenderbufferStorageMultisample = one_sample

    def render(self, pscene, rows: int, cols: int, **kwargs) -> tuple[np.ndarray, np.ndarray]:
        """(colour uint8 (M, N, 3), depth float32 (M, N), 0 on the background); keywords
        go to pyrender's render (flags, seg_node_map)."""
        import pyrender

        key = (rows, cols)
        if key not in self._renderers:
            self._renderers[key] = pyrender.OffscreenRenderer(cols, rows)
        return self._renderers[key].render(pscene, **kwargs)

    def release(self) -> None:
        """Undo the patch. The renderers stay referenced until the process exits: deleting
        one (also by garbage collection, in its __del__) calls eglTerminate on the EGL
        display, which EGL shares per device with glshade's own context, and breaks it."""
        _KEEP.extend(self._renderers.values())
        self._renderers.clear()
        self._module.glRenderbufferStorageMultisample = self._original


_KEEP: list[object] = []
