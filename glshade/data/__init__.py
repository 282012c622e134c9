"""Data that ships with glshade: the seed assignment's scene, a mallard duck.

``hw3.mat`` is the original course assignment's scene (8,758 vertices, 17,504 triangles,
per-vertex ka, kd and ks, one point light, a 1200 x 1200 camera), from the public
repository KonstantinosChatziantoniou/ComputerGraphics-Shading under the MIT licence;
the copyright notice is in ``LICENSE-hw3`` beside it. The seed program's reference
renders of it are in the repository's ``tests/data/reference/``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..scene import Scene

#: The seed's scene file, in the seed's own .mat format (read by ``glshade.load_mat``).
DUCK_MAT: Path = Path(__file__).resolve().with_name("hw3.mat")


def duck() -> Scene:
    """The seed's duck scene, as ``glshade.load_mat`` reads ``DUCK_MAT``.

    Returns
    -------
    Scene
        The assignment's scene: mesh, per-vertex material, one point light, camera.

    Examples
    --------
    >>> import glshade
    >>> scene = glshade.data.duck()
    >>> scene.mesh.faces.shape
    (17504, 3)
    """
    from ..loaders import load_mat

    return load_mat(DUCK_MAT)
