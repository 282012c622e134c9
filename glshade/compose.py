"""Composing scenes: the one place that builds a Scene from meshes, objects or a file.

A framing camera (``framing_camera``), the default light (``default_lights``), the
scene of a mesh or objects (``make_scene``) and the scene of a file with overrides
(``load_scene``): the Python API, the CLI and the batch worker all build their scenes
with these, so a scene given the same way is the same scene everywhere. Files are read
by ``glshade.loaders``; nothing here reads a file itself.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .adapters import as_objects, is_foreign, pyrender_parts
from .limits import DEFAULT_LIMITS, Limits, check_input_file
from .loaders import load_mat, override_material, read_objects
from .scene import Camera, Light, Mesh, Object, PointLight, Scene

__all__ = [
    "framing_camera",
    "default_lights",
    "make_scene",
    "load_scene",
    "from_pyrender",
    "FRAMING",
    "AMBIENT",
    "BACKGROUND",
]


def framing_camera(
    mesh: Mesh | np.ndarray,
    rows: int = 512,
    cols: int = 512,
    direction: np.ndarray | None = None,
    up: np.ndarray | None = None,
    fov_deg: float = 40.0,
) -> Camera:
    """A look-at camera that fits a bounding sphere in view from ``direction``.

    Parameters
    ----------
    mesh : Mesh or (2, 3) float
        What to frame: a mesh, or a box (lowest and highest corner), world space.
    rows, cols : int
        The image's height M and width N in pixels.
    direction : (3,) float, optional
        From the centre towards the camera, world space (default: (0, -1, 0.35)).
    up : (3,) float, optional
        The camera's up vector, world space (default: +z).
    fov_deg : float
        Vertical field of view in degrees.

    Returns
    -------
    Camera
        Focal length 1, the sensor sized to the field of view and the aspect ratio.
    """
    lo, hi = mesh.bounds if isinstance(mesh, Mesh) else np.asarray(mesh, dtype=float)
    centre, radius = (lo + hi) / 2, max(float(np.linalg.norm(hi - lo)) / 2, 1e-9)
    d = np.array([0.0, -1.0, 0.35]) if direction is None else np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    distance = radius / np.sin(np.radians(fov_deg) / 2) * 1.05
    H = W = 2 * np.tan(np.radians(fov_deg) / 2)  # sensor of focal length 1
    if cols != rows:
        W = H * cols / rows
    return Camera.look_at(
        centre + distance * d,
        centre,
        np.array([0.0, 0.0, 1.0]) if up is None else up,
        1.0,
        H,
        W,
        rows,
        cols,
    )


def default_lights(camera: Camera, bounds: Mesh | np.ndarray) -> list[PointLight]:
    """The default light of a scene given without lights (the CLI, batch and make_scene).

    One white point light beside the camera, in its image plane: moved from it by 0.6 r
    along the camera's up and 0.5 r to its left, r the camera's distance from the centre
    of ``bounds`` (so 1.27 r from the centre).

    Parameters
    ----------
    camera : Camera
        The camera the light is placed from.
    bounds : Mesh or (2, 3) float
        The lit mesh, or a box (lowest and highest corner), world space.

    Returns
    -------
    list of PointLight
        One light of intensity (1, 1, 1), world space.
    """
    lo, hi = bounds.bounds if isinstance(bounds, Mesh) else np.asarray(bounds, dtype=float)
    centre = (lo + hi) / 2
    x, y, _ = camera.rotation
    offset = camera.position - centre
    r = np.linalg.norm(offset)
    return [PointLight(centre + offset + r * (0.6 * y - 0.5 * x), (1.0, 1.0, 1.0))]


# A composed scene's ambient light and background: soft ambient under the default light, on
# white as the seed's figures are. A Scene's own defaults (scene.SCENE_IA, SCENE_BC) differ
# on purpose: see Scene's notes.
AMBIENT = (0.3, 0.3, 0.3)
BACKGROUND = (1.0, 1.0, 1.0)

# a framed camera's direction (from the centre towards the camera) and up, per up axis
FRAMING = {"z": ((0.0, -1.0, 0.35), (0.0, 0.0, 1.0)), "y": ((0.0, 0.35, 1.0), (0.0, 1.0, 0.0))}


def make_scene(
    source: Mesh | Object | Sequence[Object | Mesh] | Any,
    camera: Camera | None = None,
    lights: Sequence[Light] | None = None,
    Ia: Any = AMBIENT,
    bC: Any = BACKGROUND,
    size: tuple[int, int] = (512, 512),
    fov_deg: float = 40.0,
    up: str = "z",
) -> Scene:
    """A Scene from a mesh or objects, as the CLI and batch build one.

    Parameters
    ----------
    source : Mesh, Object or sequence of Object
        What the scene holds; also a ``trimesh.Trimesh``, a ``trimesh.Scene`` (its
        posed nodes), an open3d ``TriangleMesh`` or a sequence of them
        (``glshade.adapters``).
    camera : Camera, optional
        None frames the scene (``framing_camera``) at ``size`` with a vertical field of
        view of ``fov_deg``.
    lights : sequence of PointLight, optional
        None gives ``default_lights``; an empty list gives none (ambient only).
    Ia, bC : (3,) float
        Ambient light and background colour; default 0.3 on white (``AMBIENT``,
        ``BACKGROUND``), where a bare ``Scene`` defaults to 1 on black (see its notes).
    size : (int, int)
        (rows, cols): the height M and width N of a framed camera's image.
    fov_deg : float
        A framed camera's vertical field of view in degrees.
    up : {"z", "y"}
        The world's up axis for a framed camera: ``"z"`` views from -y, a little above;
        ``"y"`` (the convention of glTF and of most OBJ and PLY meshes, such as the
        Stanford bunny) views from +z, a little above.

    Returns
    -------
    Scene
        One mesh when ``source`` is a Mesh, else objects.

    Raises
    ------
    ValueError
        ``up`` not ``"z"`` or ``"y"``.
    """
    if up not in FRAMING:
        raise ValueError(f"up: expected 'z' or 'y', got {up!r}")
    source = as_objects(source)
    objects = (source,) if isinstance(source, (Mesh, Object)) else tuple(source)
    objects = tuple(Object(o) if isinstance(o, Mesh) else o for o in objects)
    probe = Scene(objects=objects, camera=camera or _unit_camera())
    if camera is None:
        direction, up_vector = FRAMING[up]
        camera = framing_camera(
            probe.bounds, size[0], size[1], np.array(direction), np.array(up_vector), fov_deg
        )
    if lights is None:
        lights = default_lights(camera, probe.bounds)
    if len(objects) == 1 and isinstance(source, Mesh):
        return Scene(mesh=source, camera=camera, lights=lights, Ia=Ia, bC=bC)
    return Scene(objects=objects, camera=camera, lights=lights, Ia=Ia, bC=bC)


def _unit_camera() -> Camera:
    return Camera.look_at((0.0, -1.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 1, 1, 1, 1, 1)


def load_scene(
    path: str | os.PathLike[str] | Any,
    *,
    camera: Any = None,
    lights: Any = None,
    Ia: Any = None,
    bC: Any = None,
    size: tuple[int, int] = (512, 512),
    up: str = "z",
    ka: Any = None,
    kd: Any = None,
    ks: Any = None,
    ncoeff: float | None = None,
    srgb: bool = False,
    limits: Limits = DEFAULT_LIMITS,
) -> Scene:
    """Load a file as a Scene: a seed .mat as it is, any other file's objects (see the
    module's doc) framed by a camera at ``size`` with the default light
    (``glshade.make_scene``).

    Parameters
    ----------
    path : str or os.PathLike
        A .mat, .obj (with its MTL files), .gltf, .glb, .ply, .stl or .off file; or,
        in place of a file, a ``trimesh.Trimesh``, a ``trimesh.Scene`` or an open3d
        ``TriangleMesh`` (``glshade.adapters``), composed as a file's objects are.
    camera, lights, Ia, bC : optional
        Replace the scene's camera, lights, ambient intensity and background.
    size : (rows, cols)
        The framing camera's image size, when no camera is given and the file has none.
    up : {"z", "y"}
        The world's up axis for that framing camera (``glshade.make_scene``); glTF and
        most OBJ and PLY meshes are y-up.
    ka, kd, ks : (3,) float or Texture, optional
        Replace that coefficient of every object's material (a replaced coefficient loses
        its texture; a Texture becomes the map with factor 1).
    ncoeff : float, optional
        Replaces every material's Phong exponent.
    srgb : bool
        Decode the file's 8-bit textures from sRGB (SPEC section 9 takes texels as linear).
    limits : Limits
        The budgets and allowed folders of ``glshade.limits``.

    Returns
    -------
    Scene
        One Object per mesh node (glTF), material (OBJ) or mesh, posed, with its material
        and textures.

    Raises
    ------
    FileNotFoundError
        When ``path`` is not a file.
    ValueError
        Naming the file and the argument: a missing or unreadable file it names, a
        textured material without texture coordinates, a corrupt file, a limit exceeded.

    Warns
    -----
    UnrenderedWarning
        Naming each thing the file holds that glshade does not render.
    """
    if is_foreign(path):
        converted = as_objects(path)
        objects = [Object(converted)] if isinstance(converted, Mesh) else list(converted)
        defaults: dict[str, Any] = dict(camera=None, lights=None, Ia=AMBIENT, bC=BACKGROUND)
        return _compose(objects, defaults, (ka, kd, ks, ncoeff), (camera, lights, Ia, bC),
                        size, up)  # fmt: skip
    path = Path(path)
    check_input_file(path)
    if path.suffix.lower() == ".mat":
        scene = load_mat(path)
        objects = [Object(scene.items[0].mesh)]
        defaults = dict(camera=scene.camera, lights=scene.lights, Ia=scene.Ia, bC=scene.bC)
    else:
        objects = read_objects(path, srgb=srgb, limits=limits)
        defaults = dict(camera=None, lights=None, Ia=AMBIENT, bC=BACKGROUND)
    return _compose(objects, defaults, (ka, kd, ks, ncoeff), (camera, lights, Ia, bC), size, up)


def _compose(
    objects: list[Object],
    defaults: dict[str, Any],
    material: tuple[Any, Any, Any, float | None],
    scene: tuple[Any, Any, Any, Any],
    size: tuple[int, int],
    up: str,
) -> Scene:
    """load_scene's last step: the material overrides, then the scene's."""
    ka, kd, ks, ncoeff = material
    camera, lights, Ia, bC = scene
    overrides = dict(ka=ka, kd=kd, ks=ks, ncoeff=ncoeff)
    if any(v is not None for v in overrides.values()):
        objects = [
            Object(
                o.mesh, o.pose, override_material(o.material, **overrides), o.name, o.allow_scale
            )
            for o in objects
        ]
    given = dict(camera=camera, lights=lights, Ia=Ia, bC=bC)
    fields = {k: defaults[k] if v is None else v for k, v in given.items()}
    return make_scene(objects, size=size, up=up, **fields)


def from_pyrender(
    scene: Any,
    size: tuple[int, int] = (512, 512),
    *,
    camera: Camera | None = None,
    lights: Sequence[Light] | None = None,
) -> Scene:
    """A Scene from a ``pyrender.Scene``: its posed mesh nodes, main camera and lights,
    mapped as ``glshade.adapters.pyrender_parts`` says.

    Parameters
    ----------
    scene : pyrender.Scene
        Mesh, camera and light nodes, ambient light and background colour.
    size : (int, int)
        (rows, cols) of the image (pyrender gives it to its renderer, not its camera).
    camera : Camera, optional
        Replaces the scene's camera; with neither, the scene is framed (``make_scene``).
    lights : sequence of light, optional
        Replace the scene's lights; a scene with none gets none (ambient only).

    Returns
    -------
    Scene

    Raises
    ------
    ValueError
        Not a pyrender Scene, no triangle mesh, an orthographic camera.

    Warns
    -----
    UnrenderedWarning
        Naming what is not carried over (PBR factors beyond the base colour, textures
        other than it, light ranges).
    """
    objects, own_camera, own_lights, Ia, bC = pyrender_parts(scene, size)
    return make_scene(
        objects,
        camera=camera or own_camera,
        lights=own_lights if lights is None else lights,
        Ia=Ia,
        bC=bC,
        size=size,
    )
