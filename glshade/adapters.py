"""Other libraries' meshes and scenes as glshade's: trimesh, open3d and pyrender.

One module for every conversion, so that ``make_scene``, ``load_scene``, ``Object`` and
``Mesh.from_trimesh`` accept the same things and convert them the same way:

- a ``trimesh.Trimesh``: vertices and faces; vertex colours c give the seed's material
  (ka = 0.5c, kd = 0.75c, ks = c) as ``glshade.loaders`` does for files, no colours the
  files' default grey; a ``TextureVisuals`` gives uv and its image as a ``Texture`` (the
  base colour, mapped as glTF's is, SPEC section 9). Normals are kept only when the mesh
  carries its own: trimesh computes ``vertex_normals`` lazily and caches them on first
  access, so a cached array equal to what trimesh computes itself is trimesh's and is
  dropped (glshade then computes its area-weighted normals, ``glshade.normals``); any
  other cached array was given and is kept.
- a ``trimesh.Scene``: one Object per node of ``graph.nodes_geometry``, posed by the
  node's world transform (``allow_scale`` where it scales).
- an open3d ``TriangleMesh``: vertices, triangles, vertex colours, vertex normals where
  it has them, per-corner uv and one texture (read by attribute; open3d is not imported).
- a ``pyrender.Scene`` (``pyrender_parts``; ``glshade.from_pyrender`` composes it): its
  posed mesh nodes, camera and lights, mapped as ``pyrender_parts`` says.

What cannot be carried over is named in one UnrenderedWarning per conversion.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from ._validate import is_rotation
from .loaders import UnrenderedWarning
from .scene import (
    Camera,
    DirectionalLight,
    Light,
    Material,
    Mesh,
    Object,
    PointLight,
    SpotLight,
    Texture,
    register_mesh_adapter,
)

__all__ = [
    "DEFAULT_COLOR",
    "as_objects",
    "from_open3d",
    "from_trimesh",
    "is_foreign",
    "pyrender_parts",
    "trimesh_scene_objects",
]

DEFAULT_COLOR = (0.8, 0.8, 0.8)  # as glshade.loaders gives a file with no colours
NCOEFF = 16.0  # the files' Phong exponent (glshade.loaders)


def _module(obj: Any) -> str:
    return type(obj).__module__.split(".")[0]


def _is_trimesh(obj: Any) -> bool:
    return _module(obj) == "trimesh" and type(obj).__name__ == "Trimesh"


def _is_trimesh_scene(obj: Any) -> bool:
    return _module(obj) == "trimesh" and type(obj).__name__ == "Scene"


def _is_open3d(obj: Any) -> bool:
    return _module(obj) == "open3d" and type(obj).__name__ == "TriangleMesh"


def _is_pyrender_scene(obj: Any) -> bool:
    return _module(obj) == "pyrender" and type(obj).__name__ == "Scene"


def is_foreign(obj: Any) -> bool:
    """Whether ``obj`` is a mesh or scene of a library this module converts.

    Parameters
    ----------
    obj : object
        Anything.

    Returns
    -------
    bool
        True for a trimesh Trimesh or Scene, an open3d TriangleMesh or a pyrender Scene.
    """
    return any(f(obj) for f in (_is_trimesh, _is_trimesh_scene, _is_open3d, _is_pyrender_scene))


def _warn(what: str, unrendered: list[str]) -> None:
    if unrendered:
        warnings.warn(
            f"{what}: not rendered: " + "; ".join(dict.fromkeys(unrendered)),
            UnrenderedWarning,
            stacklevel=3,
        )


def _texture_material(image: Any, factor: np.ndarray, name: str | None) -> Material:
    """SPEC section 9's base colour c = factor x texture: ka 0.5c, kd 0.75c, ks c."""
    texture = Texture(_rgb8(image), name=name)
    return Material(
        ka=0.5 * factor, kd=0.75 * factor, ks=factor, ncoeff=NCOEFF,
        ka_map=texture, kd_map=texture, ks_map=texture,
    )  # fmt: skip


def _rgb8(image: Any) -> np.ndarray:
    """(H, W, 3) from a PIL image or an array (grey, RGB or RGBA; alpha dropped)."""
    if hasattr(image, "convert"):  # PIL
        return np.asarray(image.convert("RGB"))
    a = np.asarray(image)
    if a.ndim == 2:
        a = np.repeat(a[:, :, None], 3, axis=2)
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=2)
    return np.ascontiguousarray(a[:, :, :3])


def _trimesh_normals(mesh: Any) -> np.ndarray | None:
    """The mesh's own vertex normals, or None for trimesh's lazily computed ones."""
    import trimesh

    cache = getattr(getattr(mesh, "_cache", None), "cache", {})  # trimesh 4 and 5
    cached = cache.get("vertex_normals")  # filled by a file, a user or an access
    if cached is None:
        return None
    own = trimesh.Trimesh(np.array(mesh.vertices), np.array(mesh.faces), process=False)
    if np.allclose(cached, own.vertex_normals, rtol=0.0, atol=1e-12):
        return None  # trimesh's own: glshade computes its own (area-weighted) instead
    return np.asarray(cached, dtype=np.float64)


def _trimesh_material(mesh: Any, unrendered: list[str]) -> tuple[Material, np.ndarray | None]:
    """(material, uv) from a Trimesh's visual."""
    visual: Any = getattr(mesh, "visual", None)
    kind = getattr(visual, "kind", None)
    n = len(mesh.vertices)
    if kind == "texture" and getattr(visual, "uv", None) is not None and len(visual.uv) == n:
        material = visual.material
        uv = np.asarray(visual.uv, dtype=np.float64)  # trimesh's origin: bottom-left, as ours
        image = getattr(material, "baseColorTexture", None)
        factor = np.ones(3)
        if image is not None:  # PBRMaterial
            if material.baseColorFactor is not None:
                factor = np.asarray(material.baseColorFactor, np.float64)[:3] / 255.0
            for key in ("normalTexture", "emissiveTexture", "occlusionTexture",
                        "metallicRoughnessTexture"):  # fmt: skip
                if getattr(material, key, None) is not None:
                    unrendered.append(f"{key} (only the base colour texture is rendered)")
        else:  # SimpleMaterial: its image is the colour (map_Kd)
            image = getattr(material, "image", None)
        if image is not None:
            return _texture_material(image, factor, getattr(material, "name", None)), uv
        colour = np.asarray(material.main_color, np.float64)[:3] / 255.0
        return Material.from_colors(colour, ncoeff=NCOEFF), None
    if kind == "vertex":
        vc = np.asarray(visual.vertex_colors)
        return Material.from_colors(vc[:, :3].astype(np.float64) / 255.0, ncoeff=NCOEFF), None
    if kind == "face":
        unrendered.append("face colours (glshade's colours are per vertex)")
    return Material.from_colors(DEFAULT_COLOR, ncoeff=NCOEFF), None


def from_trimesh(mesh: Any) -> Mesh:
    """A glshade Mesh from a ``trimesh.Trimesh`` (see the module's doc).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Its vertices, faces, visual (vertex colours or texture) and, when it carries
        its own, vertex normals.

    Returns
    -------
    Mesh
        In the trimesh mesh's coordinates.

    Raises
    ------
    ValueError
        ``mesh`` not a Trimesh, or what Mesh refuses (naming the argument).

    Warns
    -----
    UnrenderedWarning
        Face colours, textures other than the base colour.

    Examples
    --------
    >>> import trimesh
    >>> m = from_trimesh(trimesh.creation.box())
    >>> m.vertices.shape, m.faces.shape, m.normals is None
    ((8, 3), (12, 3), True)
    """
    if not _is_trimesh(mesh):
        raise ValueError(f"mesh: expected a trimesh.Trimesh, got {type(mesh).__name__}")
    unrendered: list[str] = []
    material, uv = _trimesh_material(mesh, unrendered)
    _warn("trimesh mesh", unrendered)
    return Mesh(
        np.asarray(mesh.vertices, dtype=np.float64),
        np.asarray(mesh.faces),
        material,
        normals=_trimesh_normals(mesh),
        uv=uv,
    )


def trimesh_scene_objects(scene: Any) -> list[Object]:
    """The posed objects of a ``trimesh.Scene``: one per node of its graph with geometry.

    Parameters
    ----------
    scene : trimesh.Scene
        Each node of ``scene.graph.nodes_geometry`` is posed by its world transform
        (``scene.graph[node]``); a transform that scales gives ``allow_scale=True``.

    Returns
    -------
    list of Object
        Named by node, in the graph's order; geometry other than triangle meshes (point
        clouds, paths) and empty meshes are left out and named in a warning.

    Raises
    ------
    ValueError
        ``scene`` holds no triangle mesh.

    Warns
    -----
    UnrenderedWarning
        What was left out.
    """
    objects: list[Object] = []
    unrendered: list[str] = []
    for node in scene.graph.nodes_geometry:
        transform, geometry_name = scene.graph[node]
        geometry = scene.geometry[geometry_name]
        if not _is_trimesh(geometry) or len(geometry.faces) == 0:
            unrendered.append(f"node {node} ({type(geometry).__name__}, not a triangle mesh)")
            continue
        pose = np.asarray(transform, dtype=np.float64)
        objects.append(
            Object(from_trimesh(geometry), pose, name=str(node), allow_scale=not _rigid(pose))
        )
    _warn("trimesh scene", unrendered)
    if not objects:
        raise ValueError("source: the trimesh.Scene holds no triangle mesh")
    return objects


def from_open3d(mesh: Any) -> Mesh:
    """A glshade Mesh from an open3d ``geometry.TriangleMesh`` (read by attribute).

    Parameters
    ----------
    mesh : open3d.geometry.TriangleMesh
        Vertices, triangles, vertex colours (floats in [0, 1]) and normals where it has
        them; ``triangle_uvs`` (one uv per corner, origin bottom-left) with its first
        texture, the corners then split into vertices of their own.

    Returns
    -------
    Mesh

    Raises
    ------
    ValueError
        ``mesh`` not a TriangleMesh, or what Mesh refuses.

    Warns
    -----
    UnrenderedWarning
        Textures beyond the first, triangle normals.
    """
    if not _is_open3d(mesh):
        raise ValueError(f"mesh: expected an open3d TriangleMesh, got {type(mesh).__name__}")
    unrendered: list[str] = []
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.triangles, dtype=np.int64).reshape(-1, 3)
    normals = np.asarray(mesh.vertex_normals, np.float64) if mesh.has_vertex_normals() else None
    colours = np.asarray(mesh.vertex_colors, np.float64) if mesh.has_vertex_colors() else None
    textures = list(getattr(mesh, "textures", []))
    uvs = np.asarray(mesh.triangle_uvs, np.float64) if mesh.has_triangle_uvs() else None
    if mesh.has_triangle_normals() and normals is None:
        unrendered.append("triangle normals (glshade's normals are per vertex)")
    if textures and uvs is not None and len(uvs) == 3 * len(f):
        if len(textures) > 1:
            unrendered.append(f"{len(textures) - 1} textures beyond the first")
        corners = f.ravel()  # one vertex per corner: uv is per corner
        material = _texture_material(np.asarray(textures[0]), np.ones(3), None)
        _warn("open3d mesh", unrendered)
        return Mesh(
            v[corners],
            np.arange(len(corners)).reshape(-1, 3),
            material,
            normals=None if normals is None else normals[corners],
            uv=uvs,
        )
    colour = DEFAULT_COLOR if colours is None or len(colours) != len(v) else colours
    _warn("open3d mesh", unrendered)
    return Mesh(v, f, Material.from_colors(colour, ncoeff=NCOEFF), normals=normals)


def as_objects(source: Any) -> Any:
    """``source`` with each foreign mesh or scene converted (others returned as they are).

    Parameters
    ----------
    source : object
        A trimesh Trimesh (to a Mesh), a trimesh Scene (to a list of Object), an open3d
        TriangleMesh (to a Mesh), or a sequence of these and glshade Objects and Meshes
        (each converted, a Scene's objects spliced in).

    Returns
    -------
    object
        A Mesh, a list of Object, or ``source`` itself when nothing needed converting.

    Raises
    ------
    ValueError
        A pyrender Scene (``glshade.from_pyrender`` keeps its camera and lights).
    """
    if _is_trimesh(source):
        return from_trimesh(source)
    if _is_open3d(source):
        return from_open3d(source)
    if _is_trimesh_scene(source):
        return trimesh_scene_objects(source)
    if _is_pyrender_scene(source):  # its camera and lights would be lost in silence
        raise ValueError("source: a pyrender.Scene goes in through glshade.from_pyrender")
    if isinstance(source, (list, tuple)) and any(is_foreign(s) for s in source):
        out: list[Any] = []
        for s in source:
            converted = as_objects(s)
            if isinstance(converted, list):
                out.extend(converted)
            else:
                out.append(Object(converted) if isinstance(converted, Mesh) else converted)
        return out
    return source


def _rigid(m: np.ndarray) -> bool:
    return is_rotation(m[:3, :3])


# -- pyrender ---------------------------------------------------------------------------


def _pyrender_material(material: Any, n: int, primitive: Any, label: str,
                       unrendered: list[str]) -> Material:  # fmt: skip
    """Phong from a pyrender material's base colour c: ka 0.5c, kd 0.75c, ks c."""
    factor = np.ones(4)
    texture = None
    if material is not None:
        if getattr(material, "baseColorFactor", None) is not None:
            factor = np.asarray(material.baseColorFactor, dtype=np.float64)
        if getattr(material, "baseColorTexture", None) is not None:
            texture = material.baseColorTexture
        for key, what in (
            ("normalTexture", "normal map"),
            ("occlusionTexture", "occlusion map"),
            ("emissiveTexture", "emission map"),
            ("metallicRoughnessTexture", "metallic-roughness map"),
        ):
            if getattr(material, key, None) is not None:
                unrendered.append(f"{what} of {label}")
        emissive = getattr(material, "emissiveFactor", None)
        if emissive is not None and np.any(np.asarray(emissive) != 0):
            unrendered.append(f"emission (emissiveFactor) of {label}")
        metallic = getattr(material, "metallicFactor", None)
        roughness = getattr(material, "roughnessFactor", None)
        if (metallic not in (None, 0.0)) or (roughness not in (None, 1.0)):
            unrendered.append(
                f"metallic-roughness (metallic {metallic}, roughness {roughness}) of {label} "
                "(Phong from the base colour)"
            )
        if getattr(material, "alphaMode", "OPAQUE") not in (None, "OPAQUE") or factor[3] < 1:
            unrendered.append(f"transparency of {label}")
    rgb = factor[:3]
    if texture is not None and primitive.texcoord_0 is not None:
        image = texture.source
        image = np.asarray(image)
        if image.dtype != np.uint8:
            image = np.clip(image, 0.0, 1.0).astype(np.float32)
        return _texture_material(image, rgb, f"base colour texture of {label}")
    if texture is not None:
        unrendered.append(f"the base colour texture of {label} (no texcoord_0)")
    colours = primitive.color_0
    if colours is not None and len(colours) == n:
        c = np.asarray(colours, dtype=np.float64)[:, :3]
        if c.max() > 1.0:  # uint8 colours
            c = c / 255.0
        return Material.from_colors(rgb * c, ncoeff=NCOEFF)
    return Material.from_colors(rgb, ncoeff=NCOEFF)


def _in_order(nodes: Any) -> list[Any]:
    """pyrender keeps nodes in sets: by name, so that named nodes come in one order."""
    return sorted(nodes, key=lambda node: node.name or "")


def _pyrender_objects(scene: Any, unrendered: list[str]) -> list[Object]:
    objects: list[Object] = []
    for node in _in_order(scene.mesh_nodes):
        world = np.asarray(scene.get_pose(node), dtype=np.float64)
        label = node.name or node.mesh.name or f"node{len(objects)}"
        for p, primitive in enumerate(node.mesh.primitives):
            name = label if len(node.mesh.primitives) == 1 else f"{label}/{p}"
            if primitive.mode != 4:  # GL_TRIANGLES
                unrendered.append(f"primitive {name} of mode {primitive.mode} (not triangles)")
                continue
            v = np.asarray(primitive.positions, dtype=np.float64)
            f = (
                np.arange(len(v)).reshape(-1, 3)
                if primitive.indices is None
                else np.asarray(primitive.indices, dtype=np.int64).reshape(-1, 3)
            )
            material = _pyrender_material(primitive.material, len(v), primitive, name, unrendered)
            uv = None
            if material.textured:  # pyrender's texcoords have glTF's top-left origin
                st = np.asarray(primitive.texcoord_0, dtype=np.float64)
                uv = np.stack([st[:, 0], 1.0 - st[:, 1]], axis=1)
            normals = None if primitive.normals is None else np.asarray(primitive.normals)
            mesh = Mesh(v, f, material, normals=normals, uv=uv)
            poses = [np.eye(4)] if primitive.poses is None else list(primitive.poses)
            for k, instance in enumerate(poses):
                pose = world @ np.asarray(instance, dtype=np.float64)
                label_k = name if len(poses) == 1 else f"{name}#{k}"
                objects.append(Object(mesh, pose, name=label_k, allow_scale=not _rigid(pose)))
    return objects


def _pyrender_camera(scene: Any, size: tuple[int, int]) -> Camera | None:
    node = scene.main_camera_node
    if node is None:
        return None
    camera = node.camera
    rows, cols = size
    kind = type(camera).__name__
    if kind == "IntrinsicsCamera":
        fx, fy, cx, cy = camera.fx, camera.fy, camera.cx, camera.cy
    elif kind == "PerspectiveCamera":  # pyrender's projection, in pixels
        t = np.tan(camera.yfov / 2.0)
        aspect = camera.aspectRatio or cols / rows
        fx, fy, cx, cy = cols / (2.0 * aspect * t), rows / (2.0 * t), cols / 2.0, rows / 2.0
    elif kind != "OrthographicCamera":
        raise ValueError(
            f"camera: a pyrender {kind} has no glshade equivalent (perspective, orthographic)"
        )
    far = camera.zfar if camera.zfar is not None and np.isfinite(camera.zfar) else None
    pose = np.asarray(scene.get_pose(node), dtype=np.float64)
    if kind == "OrthographicCamera":  # SPEC section 15: xmag, ymag are half the view's extent
        C, up, forward = pose[:3, 3], pose[:3, 1], -pose[:3, 2]  # it looks down its -z
        H, W = 2.0 * camera.ymag, 2.0 * camera.xmag
        return Camera.orthographic(C, C + forward, up, H, W, rows, cols, camera.znear, far)
    return Camera.from_gl_pose(pose, fx, fy, cx, cy, rows, cols, camera.znear, far)


def _pyrender_lights(scene: Any, unrendered: list[str]) -> list[Light]:
    lights: list[Light] = []
    for node in _in_order(scene.light_nodes):
        light = node.light
        pose = np.asarray(scene.get_pose(node), dtype=np.float64)
        position, direction = pose[:3, 3], -pose[:3, 2]  # pyrender's lights shine down -z
        intensity = np.asarray(light.color, dtype=np.float64)[:3] * light.intensity / np.pi
        kind = type(light).__name__
        if getattr(light, "range", None) is not None:
            unrendered.append(f"the range of {kind} {node.name or ''}".rstrip())
        if kind == "DirectionalLight":
            lights.append(DirectionalLight(direction, intensity))
        elif kind == "PointLight":
            lights.append(PointLight(position, intensity))
        elif kind == "SpotLight":
            inner, outer = np.degrees([light.innerConeAngle, light.outerConeAngle])
            outer = min(float(outer), 89.9)
            lights.append(SpotLight(position, direction, min(float(inner), outer), outer,
                                    intensity))  # fmt: skip
        else:
            unrendered.append(f"a pyrender {kind}")
    return lights


def pyrender_parts(
    scene: Any, size: tuple[int, int] = (512, 512)
) -> tuple[list[Object], Camera | None, list[Light], np.ndarray, np.ndarray]:
    """The parts of a ``pyrender.Scene`` as glshade's.

    - Mesh nodes, by name (pyrender keeps them in a set, in no order): one Object per
      triangle primitive (and per instance pose), posed by
      the node's world pose; positions, indices, normals and texcoord_0 as they are
      (texcoords flipped from glTF's top-left origin to SPEC section 9's bottom-left).
      A material's base colour c (factor times texture or vertex colour) gives the
      seed's Phong material ka = 0.5c, kd = 0.75c, ks = c, exponent 16.
    - The main camera: an IntrinsicsCamera's fx, fy, cx, cy as they are, a
      PerspectiveCamera's yfov (and aspect ratio) as pixels at ``size``;
      ``Camera.from_gl_pose`` turns its pose (looking down -z, y up) into glshade's. An
      OrthographicCamera's xmag, ymag give ``Camera.orthographic``'s view, 2 xmag by
      2 ymag world units, stretched to ``size`` as pyrender stretches it.
    - Lights: I0 = colour x intensity / pi, the radiance pyrender's Lambert term
      (c / pi) gives a surface lit head-on, so kd = c would match it; direction -z of
      the node. pyrender attenuates point and spot lights by 1/d^2: render with
      ``attenuation="inverse_square"`` for its falloff. Spot cone angles in degrees
      (an outer angle of 90 or more is held at 89.9).
    - Ambient light and background colour (its alpha dropped).

    Parameters
    ----------
    scene : pyrender.Scene
        Mesh, camera and light nodes.
    size : (int, int)
        (rows, cols) of the image; pyrender's cameras do not know it.

    Returns
    -------
    objects : list of Object
    camera : Camera or None
        None when the scene has no camera.
    lights : list of light
    Ia, bC : (3,) float
        Ambient light and background colour.

    Raises
    ------
    ValueError
        An orthographic camera; what Mesh or Object refuse.

    Warns
    -----
    UnrenderedWarning
        Naming what is not carried over: PBR factors beyond the base colour (metallic,
        roughness, emission, transparency), textures other than the base colour, light
        ranges, primitives that are not triangles.
    """
    if not _is_pyrender_scene(scene):
        raise ValueError(f"scene: expected a pyrender.Scene, got {type(scene).__name__}")
    unrendered: list[str] = []
    objects = _pyrender_objects(scene, unrendered)
    camera = _pyrender_camera(scene, size)
    lights = _pyrender_lights(scene, unrendered)
    Ia = np.asarray(scene.ambient_light, dtype=np.float64)[:3]
    bC = np.asarray(scene.bg_color, dtype=np.float64)[:3]
    _warn("pyrender scene", unrendered)
    if not objects:
        raise ValueError("scene: the pyrender.Scene holds no triangle mesh")
    return objects, camera, lights, Ia, bC


def _adapt(value: Any) -> Mesh | None:
    """scene.py's hook: Object(mesh=...) and Mesh.from_trimesh accept these."""
    if _is_trimesh(value):
        return from_trimesh(value)
    if _is_open3d(value):
        return from_open3d(value)
    return None


register_mesh_adapter(_adapt)
