"""Scene files to glshade Objects (SPEC sections 8 and 9): OBJ + MTL, glTF / GLB, PLY,
STL, OFF, and the seed's .mat: each file read into Objects (``read_objects``), one Mesh
(``load_mesh``) or, for a .mat, its whole Scene (``load_mat``). Building a Scene from
them (a framing camera, default lights, overrides) is ``glshade.compose``'s.

- OBJ: geometry through trimesh (one object per material, vertices split where their
  texture coordinates differ); the MTL files it names are read here, so that ``Ka Kd Ks
  Ns`` keep their exact values and ``map_Ka map_Kd map_Ks`` become textures.
- glTF 2.0 (.gltf with its buffers and images, or .glb): read here, one Object per
  primitive of each mesh node, posed by the node's world transform; a base colour c
  (factor times texture) maps as the seed's vertex colours do (ka = 0.5c, kd = 0.75c,
  ks = c). Texture coordinates flip from glTF's top-left origin to SPEC section 9's bottom-left.
- PLY / STL / OFF through trimesh: vertex colours c give the same seed material.

Paths inside a file resolve relative to that file, and files are untrusted
(glshade.limits): sizes are checked from headers first, and every file a file names must
lie in its folder (or a folder ``limits`` allows). Whatever a file holds that glshade
cannot render (normal maps, metallic-roughness, emission, transparency, ...) is named in
one UnrenderedWarning per file; nothing is dropped in silence.
"""

from __future__ import annotations

import base64
import io
import json
import os
import re
import struct
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._validate import as_float_array, is_rotation
from .limits import (
    DEFAULT_LIMITS,
    AssetBudget,
    Limits,
    RefusedInput,
    check_counts,
    check_image_file,
    check_input_file,
    check_mesh_file,
    confine,
    gltf_uri_file,
    image_size,
    open_image,
    read_regular,
    trimesh_resolver,
)
from .matfile import read_mat
from .scene import Camera, Material, Mesh, Object, PointLight, Scene, Texture

__all__ = ["UnrenderedWarning", "LoadError", "load_mat", "load_mesh", "read_objects"]


class UnrenderedWarning(UserWarning):
    """A file holds something glshade cannot render; the message names each thing."""


class LoadError(ValueError):
    """A file that cannot be rendered as it is; the message names the file and argument."""


def override_material(material: Material | None, **overrides: Any) -> Material:
    """``material`` with some of ka, kd, ks, ncoeff replaced (None: kept). A replaced
    coefficient drops its texture; a Texture given is the new map with factor 1.

    Parameters
    ----------
    material : Material or None
        The material to start from (None: ``Material()``).
    **overrides
        ``ka``, ``kd``, ``ks`` ((3,) float, scalar or Texture) and ``ncoeff``; None or
        absent keeps the material's.

    Returns
    -------
    Material
        A new material.

    Raises
    ------
    ValueError
        A value Material refuses (naming the coefficient).

    Examples
    --------
    >>> m = override_material(Material(kd=(0.8, 0.2, 0.2)), ks=0.0, ncoeff=8)
    >>> m.kd, m.ks, m.ncoeff
    (array([0.8, 0.2, 0.2]), array([0., 0., 0.]), 8.0)
    """
    base = material or Material()
    fields: dict[str, Any] = {"ncoeff": base.ncoeff}
    for k in ("ka", "kd", "ks"):
        value = overrides.get(k)
        if value is None:
            fields[k], fields[f"{k}_map"] = getattr(base, k), getattr(base, f"{k}_map")
        else:
            fields[k] = value
    if overrides.get("ncoeff") is not None:
        fields["ncoeff"] = overrides["ncoeff"]
    return Material(**fields)


def read_objects(
    path: str | os.PathLike[str],
    srgb: bool = False,
    color: Any = (0.8, 0.8, 0.8),
    limits: Limits = DEFAULT_LIMITS,
) -> list[Object]:
    """The posed, textured objects of a mesh or scene file (see the module's doc).

    Parameters
    ----------
    path : str or os.PathLike
        A .obj (with its MTL files), .gltf, .glb, .ply, .stl or .off file.
    srgb : bool
        Decode 8-bit textures from sRGB.
    color : (3,) float
        The seed material's colour for an object whose file gives it no material and no
        vertex colours.
    limits : Limits
        The budgets and allowed folders of glshade.limits.

    Returns
    -------
    list of Object
        One per mesh node's primitive (glTF), material (OBJ) or mesh, each posed in
        world space, with its material and textures; at least one.

    Raises
    ------
    FileNotFoundError
        A missing file.
    RefusedInput
        A budget exceeded, or a file it names outside the allowed folders (naming what).
    ValueError
        Naming the file and the argument for anything that cannot be read or rendered as
        it is (LoadError), the file holding no triangle mesh included.

    Warns
    -----
    UnrenderedWarning
        Once per file, naming each thing it holds that glshade does not render.
    """
    path = Path(path)
    check_input_file(path)
    if not path.is_file():
        raise FileNotFoundError(f"path: no such mesh file: {path}")
    suffix = path.suffix.lower()
    check_mesh_file(path, limits)
    unrendered: list[str] = []
    try:
        if suffix in (".gltf", ".glb"):
            objects = _read_gltf(path, unrendered, srgb, limits)
        elif suffix == ".obj":
            objects = _read_obj(path, unrendered, srgb, color, limits)
        else:
            objects = _read_trimesh(path, unrendered, color, limits)
    except (LoadError, RefusedInput):
        raise  # they name the file and the argument, or the budget
    except MemoryError as exc:
        raise _out_of_memory(path) from exc
    except Exception as exc:  # corrupt files raise many types in parsers
        raise ValueError(f"path: {path.name} could not be read as a mesh ({exc})") from exc
    if unrendered:
        warnings.warn(
            f"{path.name}: not rendered: " + "; ".join(dict.fromkeys(unrendered)),
            UnrenderedWarning,
            stacklevel=2,
        )
    if not objects:
        raise LoadError(f"path: {path.name} holds no triangle mesh")
    check_counts(  # the backstop: what was loaded, all objects together
        path.name,
        sum(len(o.mesh.vertices) for o in objects),
        sum(len(o.mesh.faces) for o in objects),
        limits,
    )
    return objects


# -- the seed's .mat, and one merged mesh -----------------------------------------------

_MAT_KEYS = (
    "R",
    "F",
    "ka",
    "kd",
    "ks",
    "ncoeff",
    "Ia",
    "S",
    "I0",
    "C",
    "K",
    "u",
    "f",
    "H",
    "W",
    "M",
    "N",
    "bC",
)


def _mat_array(data: dict[str, Any], key: str, path: Path) -> np.ndarray:
    if key not in data:
        raise ValueError(f"{key}: missing from {path.name}")
    try:
        # integer-typed scalars (uint8/uint16) become float64 before any arithmetic
        return np.asarray(data[key]).astype(np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{key}: not numeric in {path.name}") from exc


def load_mat(path: str | os.PathLike[str]) -> Scene:
    """Load a seed .mat file (the assignment's scene format) as a Scene.

    The file holds 3 x n arrays, 1-based faces and integer-typed scalars; they are
    transposed to n x 3, the faces made 0-based, and everything cast to float64 before any
    arithmetic. The file is read by ``glshade.matfile``, which fails cleanly on corrupted
    files.

    Parameters
    ----------
    path : str or os.PathLike
        The .mat file (MAT-5, compressed or not).

    Returns
    -------
    Scene
        Mesh (R, F, ka, kd, ks, ncoeff), camera (C, K, u, f, H, W, M, N), lights (S, I0),
        Ia and bC, world space.

    Raises
    ------
    FileNotFoundError
        When ``path`` is not a file.
    ValueError
        When the file is not a valid .mat, or a variable is missing, not numeric or of the
        wrong shape (the message names it).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"path: no such .mat file: {path}")
    data = read_mat(path)
    a = {k: _mat_array(data, k, path) for k in _MAT_KEYS}

    def columns(key: str) -> np.ndarray:
        v = a[key]
        if v.ndim != 2 or 3 not in v.shape:
            raise ValueError(f"{key}: expected a 3 x n array in {path.name}, got {v.shape}")
        return v.T if v.shape[0] == 3 else v

    def vector(key: str) -> np.ndarray:
        return as_float_array(a[key].reshape(-1), key, (3,))

    def scalar(key: str) -> float:
        if a[key].size != 1:
            raise ValueError(f"{key}: expected a scalar in {path.name}, got shape {a[key].shape}")
        return float(a[key].reshape(()))

    def whole(key: str) -> int:
        value = scalar(key)
        if not np.isfinite(value) or value != round(value):
            raise ValueError(f"{key}: expected a whole number in {path.name}, got {value}")
        return int(value)

    faces = columns("F") - 1.0
    material = Material(
        ka=columns("ka"), kd=columns("kd"), ks=columns("ks"), ncoeff=scalar("ncoeff")
    )
    mesh = Mesh(columns("R"), faces, material)
    # the file's names for its lights' positions and intensities, in its errors
    S, I0 = (as_float_array(columns(k), k, (None, 3)) for k in ("S", "I0"))
    if S.shape != I0.shape:
        raise ValueError(f"I0: {I0.shape[0]} intensities for {S.shape[0]} lights in {path.name}")
    lights = [PointLight(s, i) for s, i in zip(S, I0, strict=True)]
    camera = Camera.look_at(
        vector("C"),
        vector("K"),
        vector("u"),
        scalar("f"),
        scalar("H"),
        scalar("W"),
        whole("M"),
        whole("N"),
    )
    return Scene(mesh=mesh, camera=camera, lights=lights, Ia=vector("Ia"), bC=vector("bC"))


def load_mesh(
    path: str | os.PathLike[str],
    ka: Any = None,
    kd: Any = None,
    ks: Any = None,
    ncoeff: float = 16.0,
    color: Any = (0.8, 0.8, 0.8),
    limits: Limits = DEFAULT_LIMITS,
) -> Mesh:
    """Load one Mesh from a mesh file (OBJ + MTL, glTF / GLB, PLY, STL, OFF), read by
    ``read_objects`` as ``glshade.load_scene`` reads it.

    The file's material is kept (MTL, glTF base colour and textures); vertex colours c,
    when the file has no other material, give the seed's material ka = 0.5c, kd = 0.75c,
    ks = c; otherwise ``color`` does. ``ka``, ``kd``, ``ks``, ``ncoeff`` given here
    override either. The objects of a scene file are taken to world space by their poses
    and merged into one mesh, which needs untextured materials (or one object):
    ``load_scene`` keeps them apart. The file is treated as untrusted
    (``glshade.limits``): its announced sizes are checked first, and the files it names
    must lie beside it.

    Parameters
    ----------
    path : str or os.PathLike
        The mesh file.
    ka, kd, ks : (3,) or (V, 3) float, or Texture, optional
        Coefficients that override the file's (an overridden one loses its texture).
    ncoeff : float
        The Phong exponent.
    color : (3,) float
        The colour of a mesh without a material or vertex colours, in [0, 1].
    limits : Limits
        The bounds an untrusted file must keep within.

    Returns
    -------
    Mesh
        Vertices (V, 3) float64, faces (T, 3) int64, the material, the file's normals (or
        None: computed at render time) and texture coordinates (V, 2) when textured.

    Raises
    ------
    FileNotFoundError
        When ``path`` is not a file.
    ValueError
        When the file holds no triangle mesh, breaks a limit, names a missing file, holds
        several textured objects, or a material value is invalid.
    """
    objects = read_objects(path, color=as_float_array(color, "color", (3,)), limits=limits)
    overrides = dict(ka=ka, kd=kd, ks=ks, ncoeff=ncoeff)
    materials = [o.material or Material() for o in objects]
    if len(objects) == 1 and objects[0].identity:
        mesh = objects[0].mesh
        material = override_material(materials[0], **overrides)
        return Mesh(mesh.vertices, mesh.faces, material, mesh.normals, mesh.uv)
    if any(m.textured for m in materials):
        raise ValueError(
            f"path: {Path(path).name} holds {len(objects)} objects with textures; "
            "glshade.load_scene keeps them apart"
        )
    offsets = np.cumsum([0] + [len(o.mesh.vertices) for o in objects])
    faces = np.concatenate([o.mesh.faces + k for o, k in zip(objects, offsets, strict=False)])
    mat = np.concatenate(
        [m.per_vertex_arrays(len(o.mesh.vertices)) for o, m in zip(objects, materials, strict=True)]
    )
    uniform = bool(np.all(mat == mat[:1]))  # one material for all: keep it uniform
    ka, kd, ks = (mat[0, k : k + 3] if uniform else mat[:, k : k + 3] for k in (0, 3, 6))
    merged = Material(ka, kd, ks, ncoeff=materials[0].ncoeff)
    normals = None
    if all(o.mesh.normals is not None for o in objects):
        normals = np.concatenate([o.mesh.normals @ o.normal_matrix.T for o in objects])
    vertices = np.concatenate([o.world_vertices() for o in objects])
    return Mesh(vertices, faces, override_material(merged, **overrides), normals)


def _out_of_memory(path: Path) -> MemoryError:
    return MemoryError(
        f"path: {path.name}: memory ran out while loading it (within glshade.limits; "
        "lower them, e.g. Limits(max_asset_texture_pixels=...), or give it more memory)"
    )


# -- textures --------------------------------------------------------------------------


def read_texture(
    source: Path | bytes,
    name: str,
    unrendered: list[str],
    wrap: Any = "repeat",
    srgb: bool = False,
    limits: Limits = DEFAULT_LIMITS,
) -> Texture:
    """A Texture from a PNG or JPEG file or its bytes (Pillow's PNG and JPEG decoders only,
    whatever the name says: ``limits.open_image``): 8-bit texels as t/255, 16-bit
    as t/65535; an alpha channel is left out (named in ``unrendered`` unless opaque).
    Its width x height is checked against ``limits`` from the header, before decoding.

    Parameters
    ----------
    source : pathlib.Path or bytes
        The image file, or its bytes (an embedded glTF image).
    name : str
        What to call it in errors and in ``unrendered``.
    unrendered : list of str
        Appended to with what the image holds that glshade does not render.
    wrap : str or (str, str)
        The Texture's wrap: ``"repeat"`` or ``"clamp"``, or a (u, v) pair.
    srgb : bool
        Decode 8-bit texels from sRGB.
    limits : Limits
        ``max_texture_pixels``, and for a file ``max_bytes``.

    Returns
    -------
    Texture
        Grey images as three equal channels.

    Raises
    ------
    RefusedInput
        Past ``max_texture_pixels`` (or a file past ``max_bytes``, or a decompression
        bomb).
    ValueError
        Not a PNG or JPEG image (LoadError), or a wrap the Texture refuses.
    """
    if isinstance(source, Path):
        check_image_file(source, limits)
        source = read_regular(source)  # the file, still regular when read
    try:
        image = open_image(io.BytesIO(source) if isinstance(source, bytes) else source)
    except RefusedInput:
        raise
    except Exception as exc:
        raise LoadError(f"{name}: not a readable PNG or JPEG image ({exc})") from exc
    width, height = image.size
    limits.check("max_texture_pixels", width * height, f"{name}: {width} x {height} pixels")
    try:
        image.load()
    except MemoryError:
        raise
    except Exception as exc:
        raise LoadError(f"{name}: not a readable image ({exc})") from exc
    # one copy of the texels alive at a time: some 15 bytes a pixel at the peak
    if image.mode in ("I;16", "I;16B", "I;16L", "I"):
        grey = (np.asarray(image).astype(np.float64) / 65535.0).astype(np.float32)
        image = None
        texels = np.repeat(grey[:, :, None], 3, axis=2)
        del grey
    else:
        if "A" in image.getbands() or "transparency" in image.info:
            alpha = np.asarray(image.getchannel("A") if "A" in image.getbands()
                               else image.convert("RGBA").getchannel("A"))  # fmt: skip
            if alpha.min() < 255:
                unrendered.append(f"the alpha channel of {name}")
            del alpha
        texels = np.asarray(image if image.mode == "RGB" else image.convert("RGB"))
        image = None
    return Texture(texels, wrap=wrap, srgb=srgb, name=name)


# -- OBJ + MTL -------------------------------------------------------------------------

_MTL_RENDERED = {"newmtl", "ka", "kd", "ks", "ns", "map_ka", "map_kd", "map_ks"}
_MTL_NAMES = {
    "bump": "bump map",
    "map_bump": "bump map",
    "norm": "normal map",
    "map_kn": "normal map",
    "disp": "displacement map",
    "ke": "emission (Ke)",
    "map_ke": "emission map",
    "d": "transparency (d)",
    "tr": "transparency (Tr)",
    "map_d": "transparency map",
    "tf": "transmission (Tf)",
    "ni": "refraction index (Ni)",
    "map_ns": "specular exponent map",
    "refl": "reflection map",
    "pr": "PBR roughness (Pr)",
    "pm": "PBR metallic (Pm)",
    "map_pr": "PBR roughness map",
    "map_pm": "PBR metallic map",
}


_MAP_LINE = re.compile(r"^[ \t]*(?:map_\w+|bump|disp|decal|refl|norm)[ \t]", re.M | re.I)


def _read_mtl(
    path: Path, obj: Path, unrendered: list[str], budget: AssetBudget
) -> dict[str, dict[str, Any]]:
    """The materials of an MTL file: {name: {'ka' | 'kd' | 'ks': (3,), 'ns': float,
    'map_kd' | ...: (Path, wrap)}}; what glShade does not render goes to ``unrendered``."""
    if not path.is_file():
        raise LoadError(f"mtllib: {obj.name} names material file {path.name}, not found")
    limits = budget.limits
    materials: dict[str, dict[str, Any]] = {}
    current: dict[str, Any] | None = None
    where = path.name
    text = read_regular(path).decode("utf-8", "replace")
    # every map statement names a file, which trimesh's resolver opens again
    budget.add_references(len(_MAP_LINE.findall(text)), where)
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        key, _, rest = line.partition(" ")
        key, rest = key.lower(), rest.strip()
        if key == "newmtl":
            current = materials.setdefault(rest, {})
            continue
        if current is None:
            raise LoadError(f"newmtl: {where} line {number}: {key} before any newmtl")
        if key in ("ka", "kd", "ks"):
            values = rest.split()
            if values and values[0] in ("spectral", "xyz"):
                unrendered.append(f"{key.capitalize()} {values[0]} colours in {where}")
                continue
            rgb = [float(x) for x in values[:3]]
            current[key] = np.array((rgb * 3)[:3] if len(rgb) == 1 else rgb, dtype=np.float64)
        elif key == "ns":
            current["ns"] = float(rest.split()[0])
        elif key in ("map_ka", "map_kd", "map_ks"):
            current[key] = _map_statement(rest, path, key, unrendered, limits)
        elif key == "illum":
            if rest.split()[0] not in ("1", "2"):
                unrendered.append(f"illum {rest} (glshade renders illum 2, Phong)")
        elif key in ("d", "tr"):
            value = float(rest.split()[-1])
            opaque = value >= 1.0 if key == "d" else value <= 0.0
            if not opaque:
                unrendered.append(f"{_MTL_NAMES[key]} of material in {where}")
        elif key == "ni" or (key == "ke" and not np.any([float(x) for x in rest.split()[:3]])):
            continue  # a refraction index without transparency, or black emission: no effect
        else:
            unrendered.append(f"{_MTL_NAMES.get(key, key)} in {where}")
    return materials


def _map_statement(
    rest: str, mtl: Path, key: str, unrendered: list[str], limits: Limits
) -> tuple[Path, str]:
    """A map_* statement's file (relative to the MTL file, confined to its folder) and
    wrap (-clamp on/off)."""
    tokens = rest.split()
    wrap = "repeat"
    counts = {"-clamp": 1, "-blendu": 1, "-blendv": 1, "-cc": 1, "-bm": 1, "-imfchan": 1}
    counts.update({"-o": 3, "-s": 3, "-t": 3, "-mm": 2, "-texres": 1, "-boost": 1})
    i = 0
    while i < len(tokens) and tokens[i].startswith("-") and tokens[i].lower() in counts:
        option = tokens[i].lower()
        n = counts[option]
        args = tokens[i + 1 : i + 1 + n]
        identity = {"-s": ["1", "1", "1"], "-o": ["0", "0", "0"]}.get(option)
        if option == "-clamp":
            wrap = "clamp" if args and args[0].lower() == "on" else "repeat"
        elif identity is None or args != identity[: len(args)]:
            unrendered.append(f"{key} option {option} {' '.join(args)} in {mtl.name}")
        i += 1 + n
    name = " ".join(tokens[i:])
    if not name:
        raise LoadError(f"{key}: {mtl.name} gives no texture file")
    path = confine(mtl, name.replace("\\", "/"), limits)
    if not path.is_file():
        raise LoadError(f"{key}: {mtl.name} names texture file {name}, not found at {path}")
    return path, wrap


def _read_obj(
    path: Path, unrendered: list[str], srgb: bool, color: Any, limits: Limits
) -> list[Object]:
    import trimesh

    text = path.read_text(errors="replace")
    libraries: dict[str, dict[str, Any]] = {}
    used: list[str] = []
    has_normals = False
    library_files: list[Path] = []
    budget = AssetBudget(path, limits)  # the OBJ, its MTL files and their textures
    for raw in text.splitlines():
        key, _, rest = raw.strip().partition(" ")
        if key == "mtllib":
            for name in rest.split():
                library = confine(path, name, limits)
                library_files.append(library)
                if library.is_file():
                    budget.add_file(library)  # before it is read
                budget.add_references(1, path.name)
                libraries.update(_read_mtl(library, path, unrendered, budget))
        elif key == "usemtl":
            used.append(rest.strip())
        elif key == "vn":
            has_normals = True
    for name in dict.fromkeys(used):
        if name not in libraries:
            unrendered.append(f"usemtl {name} (no such material in the MTL files)")
    maps = {m[0] for mtl in libraries.values() for k, m in mtl.items() if k.startswith("map_")}
    for file in sorted(maps):  # every texture's bytes and pixels before any is decoded
        budget.add_file(file)
        budget.add_image(file, file.name, *check_image_file(file, limits))
    resolver = trimesh_resolver(path, limits, text=library_files, budget=budget)
    with open(path, "rb") as fh:
        loaded: Any = trimesh.load(
            fh, file_type="obj", force="scene", process=False, resolver=resolver
        )
    resolver.raise_refused()
    textures: dict[tuple[Path, str], Texture] = {}
    objects = []
    for node in loaded.graph.nodes_geometry:
        transform, geometry_name = loaded.graph[node]
        geometry = loaded.geometry[geometry_name]
        if not isinstance(geometry, trimesh.Trimesh) or len(geometry.faces) == 0:
            continue
        visual = geometry.visual
        vertices = np.asarray(geometry.vertices, dtype=np.float64)
        uv = getattr(visual, "uv", None)
        uv = None if uv is None or len(uv) != len(vertices) else np.asarray(uv, np.float64)
        material_name = getattr(getattr(visual, "material", None), "name", None)
        mtl = libraries.get(material_name) if material_name is not None else None
        if mtl is None:
            material = _vertex_colour_material(geometry, color)
        else:
            if getattr(visual, "kind", None) == "vertex":
                unrendered.append("vertex colours beside an MTL material")
            fields: dict[str, Any] = {}
            defaults = Material()
            for k in ("ka", "kd", "ks"):
                fields[k] = mtl.get(k, getattr(defaults, k))
                if f"map_{k}" in mtl:
                    if uv is None:
                        raise LoadError(
                            f"uv: {path.name}: material {material_name} has map_{k.capitalize()}"
                            " but its faces have no texture coordinates (vt)"
                        )
                    file, wrap = mtl[f"map_{k}"]
                    if (file, wrap) not in textures:
                        textures[file, wrap] = read_texture(
                            file, file.name, unrendered, wrap, srgb, limits
                        )
                    fields[f"{k}_map"] = textures[file, wrap]
            fields["ncoeff"] = mtl.get("ns", defaults.ncoeff)
            material = Material(**fields)
        normals = np.asarray(geometry.vertex_normals) if has_normals else None
        mesh = Mesh(vertices, geometry.faces, material, normals=normals, uv=uv)
        pose = np.asarray(transform, dtype=np.float64)
        objects.append(Object(mesh, pose, name=str(node), allow_scale=not _rigid(pose)))
    return objects


# -- PLY, STL, OFF ---------------------------------------------------------------------


def _vertex_colour_material(geometry: Any, color: Any) -> Material:
    """The seed's material from a mesh's vertex colours, else from ``color``."""
    c: Any = color
    visual = getattr(geometry, "visual", None)
    if visual is not None and getattr(visual, "kind", None) == "vertex":
        vc = np.asarray(visual.vertex_colors)
        if vc.shape[0] == len(geometry.vertices):
            c = vc[:, :3].astype(np.float64) / 255.0
    return Material.from_colors(c, ncoeff=16.0)


def _read_trimesh(path: Path, unrendered: list[str], color: Any, limits: Limits) -> list[Object]:
    import trimesh

    resolver = trimesh_resolver(path, limits)
    with open(path, "rb") as fh:
        loaded = trimesh.load(
            fh, file_type=path.suffix.lstrip(".").lower(), force="mesh", process=False,
            resolver=resolver,
        )  # fmt: skip
    resolver.raise_refused()
    if not isinstance(loaded, trimesh.Trimesh):
        raise LoadError(f"path: {path.name} holds no triangle mesh")
    visual = getattr(loaded, "visual", None)
    if visual is not None and getattr(visual, "kind", None) == "face":
        unrendered.append("face colours (glshade's colours are per vertex)")
    material = _vertex_colour_material(loaded, color)
    mesh = Mesh(np.asarray(loaded.vertices, np.float64), loaded.faces, material)
    return [Object(mesh, name=path.stem)]


# -- glTF 2.0 --------------------------------------------------------------------------

_COMPONENTS = {5120: "i1", 5121: "u1", 5122: "i2", 5123: "u2", 5125: "u4", 5126: "f4"}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_WRAP = {10497: "repeat", 33071: "clamp", 33648: "mirrored repeat"}


def _glb_chunks(data: bytes, name: str) -> tuple[dict[str, Any], bytes | None]:
    magic, version, _length = struct.unpack_from("<4sII", data, 0)
    if magic != b"glTF" or version != 2:
        raise LoadError(f"path: {name} is not a glTF 2.0 binary file")
    offset, document, binary = 12, None, None
    while offset + 8 <= len(data):
        size, kind = struct.unpack_from("<II", data, offset)
        chunk = data[offset + 8 : offset + 8 + size]
        if kind == 0x4E4F534A:
            document = json.loads(chunk.decode("utf-8"))
        elif kind == 0x004E4942:
            binary = bytes(chunk)
        offset += 8 + size
    if not isinstance(document, dict):
        raise LoadError(f"path: {name} has no JSON chunk")
    return document, binary


class _Gltf:
    """A glTF document with its buffers, read lazily (paths relative to the file)."""

    def __init__(self, path: Path, unrendered: list[str], srgb: bool, limits: Limits) -> None:
        data = path.read_bytes()
        self.path, self.unrendered, self.srgb, self.limits = path, unrendered, srgb, limits
        if path.suffix.lower() == ".glb":
            self.doc, self.binary = _glb_chunks(data, path.name)
        else:
            self.doc, self.binary = json.loads(data.decode("utf-8")), None
        self._buffers: dict[int, bytes] = {}
        self._textures: dict[int, Texture] = {}
        self.budget = AssetBudget(path, limits)  # the images decoded, all together

    def uri(self, uri: str, what: str) -> bytes:
        if uri.startswith("data:"):
            return base64.b64decode(uri.split(",", 1)[1])
        file = gltf_uri_file(self.path, uri, self.limits)
        if not file.is_file():
            raise LoadError(f"{what}: {self.path.name} names file {uri}, not found at {file}")
        return read_regular(file)

    def buffer(self, index: int) -> bytes:
        if index not in self._buffers:
            spec = self.doc["buffers"][index]
            if "uri" in spec:
                self._buffers[index] = self.uri(spec["uri"], f"buffers[{index}].uri")
            elif self.binary is not None and index == 0:
                self._buffers[index] = self.binary
            else:
                raise LoadError(f"buffers[{index}]: {self.path.name} gives it no data")
        return self._buffers[index]

    def buffer_view(self, index: int) -> tuple[bytes, int, int, int | None]:
        view = self.doc["bufferViews"][index]
        return (
            self.buffer(view["buffer"]),
            view.get("byteOffset", 0),
            view["byteLength"],
            view.get("byteStride"),
        )

    def accessor(self, index: int) -> np.ndarray:
        """(count, width) float64 (or integer for indices), normalised as the file says."""
        spec = self.doc["accessors"][index]
        if "sparse" in spec:
            raise LoadError(f"accessors[{index}]: {self.path.name}: sparse accessors unsupported")
        dtype = np.dtype(_COMPONENTS[spec["componentType"]]).newbyteorder("<")
        width, count = _WIDTH[spec["type"]], spec["count"]
        if "bufferView" not in spec:
            out = np.zeros((count, width), dtype=dtype)
        else:
            data, offset, length, stride = self.buffer_view(spec["bufferView"])
            offset += spec.get("byteOffset", 0)
            item = dtype.itemsize * width
            stride = stride or item
            if count and offset + stride * (count - 1) + item > len(data):
                raise LoadError(f"accessors[{index}]: {self.path.name}: data out of range")
            out = np.ndarray((count, width), dtype, data, offset, (stride, dtype.itemsize))
        if spec.get("normalized") and dtype.kind in "iu":
            top = float(np.iinfo(dtype).max)
            return np.maximum(out.astype(np.float64) / top, -1.0)
        return out.astype(np.float64) if dtype.kind == "f" else out.astype(np.int64)

    def texture(self, index: int, what: str) -> Texture:
        if index in self._textures:
            return self._textures[index]
        spec = self.doc["textures"][index]
        if "source" not in spec:
            raise LoadError(f"textures[{index}]: {self.path.name}: no image source")
        image = self.doc["images"][spec["source"]]
        label = (
            image.get("uri") if "uri" in image and not image["uri"].startswith("data:") else None
        )
        name = label or image.get("name") or f"images[{spec['source']}]"
        if "uri" in image:
            data = self.uri(image["uri"], f"images[{spec['source']}].uri")
        else:
            buffer, offset, length, _ = self.buffer_view(image["bufferView"])
            data = buffer[offset : offset + length]
        wrap = ["repeat", "repeat"]
        if "sampler" in spec:
            sampler = self.doc["samplers"][spec["sampler"]]
            for k, key in enumerate(("wrapS", "wrapT")):
                mode = _WRAP.get(sampler.get(key, 10497), "repeat")
                if mode == "mirrored repeat":
                    self.unrendered.append(f"{key} mirrored repeat of {what} (repeat used)")
                    mode = "repeat"
                wrap[k] = mode
            for key in ("magFilter", "minFilter"):
                if sampler.get(key) in (9728, 9984, 9986):
                    self.unrendered.append(f"nearest {key} of {what} (bilinear used)")
        size = image_size(data)  # from the header, before decoding
        if size is not None:
            self.budget.add_image(("images", spec["source"]), f"{self.path.name}:{name}", *size)
        texture = read_texture(
            data, f"{self.path.name}:{name}", self.unrendered, wrap, self.srgb, self.limits
        )
        self._textures[index] = texture
        return texture


def _node_matrix(node: dict[str, Any]) -> np.ndarray:
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T  # column-major
    t = np.array(node.get("translation", (0.0, 0.0, 0.0)), dtype=np.float64)
    x, y, z, w = np.array(node.get("rotation", (0.0, 0.0, 0.0, 1.0)), dtype=np.float64)
    s = np.array(node.get("scale", (1.0, 1.0, 1.0)), dtype=np.float64)
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r * s
    m[:3, 3] = t
    return m


def _gltf_material(gltf: _Gltf, index: int | None, colors: np.ndarray | None) -> Material:
    """SPEC section 9: base colour c = factor x texture (x vertex colour) -> ka 0.5c, kd 0.75c,
    ks c; everything else the material holds is named as not rendered."""
    doc, unrendered = gltf.doc, gltf.unrendered
    spec = doc["materials"][index] if index is not None else {}
    label = f"material {spec.get('name') or index}"
    pbr = spec.get("pbrMetallicRoughness", {})
    factor = np.array(pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0)), dtype=np.float64)
    for key, what in (
        ("normalTexture", "normal map"),
        ("occlusionTexture", "occlusion map"),
        ("emissiveTexture", "emission map"),
    ):
        if key in spec:
            unrendered.append(f"{what} ({key}) of {label}")
    if np.any(np.asarray(spec.get("emissiveFactor", (0, 0, 0))) != 0):
        unrendered.append(f"emission (emissiveFactor) of {label}")
    if any(k in pbr for k in ("metallicFactor", "roughnessFactor", "metallicRoughnessTexture")):
        unrendered.append(f"metallic-roughness of {label} (Phong from the base colour)")
    if spec.get("alphaMode", "OPAQUE") != "OPAQUE" or factor[3] < 1.0:
        unrendered.append(f"transparency (alphaMode {spec.get('alphaMode', 'OPAQUE')}) of {label}")
    for extension in spec.get("extensions", {}):
        unrendered.append(f"{extension} of {label}")
    rgb = factor[:3]
    texture = None
    if "baseColorTexture" in pbr:
        info = pbr["baseColorTexture"]
        if info.get("texCoord", 0) != 0:
            unrendered.append(f"texCoord {info['texCoord']} of {label} (TEXCOORD_0 used)")
        if "extensions" in info:
            unrendered.extend(f"{e} of {label}" for e in info["extensions"])
        texture = gltf.texture(info["index"], f"the base colour texture of {label}")
    if texture is not None:
        if colors is not None:
            unrendered.append(f"vertex colours (COLOR_0) beside the texture of {label}")
        return Material(
            ka=0.5 * rgb, kd=0.75 * rgb, ks=rgb, ncoeff=16.0,
            ka_map=texture, kd_map=texture, ks_map=texture,
        )  # fmt: skip
    c = rgb if colors is None else rgb * colors[:, :3]
    return Material.from_colors(c, ncoeff=16.0)


def _read_gltf(path: Path, unrendered: list[str], srgb: bool, limits: Limits) -> list[Object]:
    gltf = _Gltf(path, unrendered, srgb, limits)
    doc = gltf.doc
    required = doc.get("extensionsRequired", [])
    if required:
        raise LoadError(f"extensionsRequired: {path.name} needs {', '.join(required)}")
    for key, what in (("animations", "animations"), ("skins", "skins"), ("cameras", "cameras")):
        if doc.get(key):
            unrendered.append(f"{len(doc[key])} {what}")
    for extension in doc.get("extensionsUsed", []):
        if extension != "KHR_materials_emissive_strength":
            unrendered.append(f"extension {extension}")
    nodes = doc.get("nodes", [])
    scenes = doc.get("scenes", [])
    if scenes:
        roots: Sequence[int] = scenes[doc.get("scene", 0)].get("nodes", [])
    else:  # no scene: every node that is nobody's child
        children = {c for n in nodes for c in n.get("children", [])}
        roots = [i for i in range(len(nodes)) if i not in children]
    objects: list[Object] = []
    stack = [(i, np.eye(4)) for i in reversed(list(roots))]
    seen: set[int] = set()
    while stack:
        index, parent = stack.pop()
        if index in seen:
            raise LoadError(f"nodes[{index}]: {path.name}: the node graph has a cycle")
        seen.add(index)
        node = nodes[index]
        world = parent @ _node_matrix(node)
        if "mesh" in node:
            objects.extend(_gltf_mesh_objects(gltf, node, index, world))
        stack.extend((c, world) for c in reversed(node.get("children", [])))
    return objects


def _gltf_mesh_objects(
    gltf: _Gltf, node: dict[str, Any], index: int, world: np.ndarray
) -> list[Object]:
    mesh_spec = gltf.doc["meshes"][node["mesh"]]
    label = node.get("name") or mesh_spec.get("name") or f"node{index}"
    out = []
    primitives = mesh_spec["primitives"]
    for p, primitive in enumerate(primitives):
        name = label if len(primitives) == 1 else f"{label}/{p}"
        mode = primitive.get("mode", 4)
        if mode != 4:
            gltf.unrendered.append(f"primitive {name} of mode {mode} (not triangles)")
            continue
        if primitive.get("targets"):
            gltf.unrendered.append(f"morph targets of {name}")
        attributes = primitive["attributes"]
        vertices = gltf.accessor(attributes["POSITION"])
        faces = (
            gltf.accessor(primitive["indices"]).reshape(-1, 3)
            if "indices" in primitive
            else np.arange(len(vertices)).reshape(-1, 3)
        )
        normals = gltf.accessor(attributes["NORMAL"]) if "NORMAL" in attributes else None
        uv = None
        if "TEXCOORD_0" in attributes:
            st_ = gltf.accessor(attributes["TEXCOORD_0"])
            uv = np.stack([st_[:, 0], 1.0 - st_[:, 1]], axis=1)  # top-left -> bottom-left
        colors = gltf.accessor(attributes["COLOR_0"]) if "COLOR_0" in attributes else None
        material = _gltf_material(gltf, primitive.get("material"), colors)
        if material.textured and uv is None:
            raise LoadError(
                f"uv: {gltf.path.name}: primitive {name} has a base colour texture but no "
                "TEXCOORD_0"
            )
        mesh = Mesh(
            vertices, faces, material, normals=normals, uv=uv if material.textured else None
        )
        out.append(Object(mesh, world, name=name, allow_scale=not _rigid(world)))
    return out


def _rigid(m: np.ndarray) -> bool:
    return is_rotation(m[:3, :3])
