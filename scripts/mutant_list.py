"""The hand-written mutants of scripts/mutants.py, as data: one row per mutant.

Each row is ``M(module, kind, name, tests, edit, ...)``:

- ``module``: the row of the score table it counts in;
- ``kind``: what sort of mistake it is (KINDS);
- ``name``: unique, short, what the mistake is;
- ``tests``: the pytest arguments that cover it (files, ``file::test`` or ``-k``), the
  test expected to kill it first, since pytest runs with ``-x``;
- each ``edit`` is ``(path, before, after)``: ``before`` must occur exactly once in the
  file (a mutant whose text has gone is reported STALE, not run).

A mutant with edits in ``shaders/`` and in ``glshade/`` makes the same mistake in both
languages at once (kind ``both``): GPU-vs-reference parity cannot see it, only a value
known in closed form can. Rows are independent, one per line group, so that a merge
conflict is one row's.
"""

from __future__ import annotations

from typing import NamedTuple


class Mutant(NamedTuple):
    module: str
    kind: str
    name: str
    tests: tuple[str, ...]
    edits: tuple[tuple[str, str, str], ...]


KINDS = {
    "both": "the same mistake in the GLSL and the NumPy at once",
    "oracle": "a mistake in what other tests compare against (the reference, a count, a record)",
    "off-by-one": "an index, a count or a bound off by one",
    "order": "operations or operands in the other order, a layout read the other way",
    "threshold": "a comparison at a threshold moved by one (> for >=, < for <=)",
    "flip": "a comparison or condition reversed",
    "sign": "a sign flipped",
    "guard": "a clamp, a check or a guard dropped",
    "constant": "a constant changed",
    "swap": "one operand or argument for another",
}


def M(
    module: str, kind: str, name: str, tests: tuple[str, ...], *edits: tuple[str, str, str]
) -> Mutant:
    assert kind in KINDS, kind
    return Mutant(module, kind, name, tests, edits)


SHADOWS = ("tests/test_shadows.py",)
LG = "shaders/lighting.glsl"
LP = "glshade/lighting.py"
# the tests with values known in closed form for each light type, term and shading
ANALYTIC = (
    "tests/test_lights.py",
    "tests/test_render.py",
    "tests/test_lighting.py",
    "tests/test_hard_cases.py",
)
GLSL = (
    "tests/test_lighting.py",
    "tests/test_render.py",
    "tests/test_hard_cases.py",
    "tests/test_parity.py",
)
TEX = ("tests/test_textures.py",)
BUDGET = ("tests/test_budget.py",)
BOP = ("tests/test_bop.py", "tests/test_batch_bop.py")
BATCH = ("tests/test_batch.py", "-k", "not sigterm and not shards_run_as and not dies_with")
JOURNAL = (
    "tests/test_batch.py",
    "-k",
    "journal or torn or resume or status or edited or whole or records_say",
)
SCENES = ("tests/test_batch_scenes.py",)
CAMERA = ("tests/test_camera.py", "tests/test_cameras.py")
# the untrusted-input tests that need no subprocess, FIFO, device or memory limit (those
# take 5 to 20 s each and test confinement, not the limits' arithmetic)
UNTRUSTED = (
    "tests/test_untrusted.py",
    "tests/test_bad_input.py",
    "-k",
    "not device and not fifo and not memory and not external and not swapped and not eps "
    "and not jpeg and not bomb and not corrupted",
)
LOADERS = ("tests/test_loaders.py", "tests/test_textures.py", "tests/test_io.py")
CHECK = (
    "tests/test_check.py",
    "-k",
    "tolerance or pixel_budget or coverage_mismatch or edge_allowance",
)
MISTAKES = ("tests/test_check.py", "-k", "matches_its_own_numpy or mistakes_glsl")
GRADE = ("tests/test_grade.py", "-k", "by_hand or rubric")
SEED = ("tests/test_seed.py",)

MUTANTS: list[Mutant] = [
    # ---- both languages at once: shaders/lighting.glsl and glshade/lighting.py --------
    M(
        "lighting",
        "both",
        "diffuse: max(N.L, 0) dropped",
        ANALYTIC,
        (LG, "max(dot(N, L), 0.0)", "dot(N, L)"),
        (
            LP,
            "attenuation_factor(d, attenuation) * np.maximum(n_dot_l, 0.0)",
            "attenuation_factor(d, attenuation) * n_dot_l",
        ),
    ),
    M(
        "lighting",
        "both",
        "attenuation: c1 and c2 swapped",
        ANALYTIC + ("tests/test_parity.py",),
        (
            LG,
            "u_attenuation.y * d + u_attenuation.z * d * d",
            "u_attenuation.z * d + u_attenuation.y * d * d",
        ),
        (LP, "c0 + c1 * d + c2 * d * d", "c0 + c2 * d + c1 * d * d"),
    ),
    M(
        "lighting",
        "both",
        "attenuation: c0 dropped",
        ANALYTIC + ("tests/test_parity.py",),
        (LG, "(u_attenuation.x + u_attenuation.y * d", "(u_attenuation.y * d"),
        (LP, "1.0 / (c0 + c1 * d", "1.0 / (c1 * d"),
    ),
    M(
        "lighting",
        "both",
        "specular: R = 2(N.L)N + L",
        ANALYTIC,
        (LG, "vec3 R = 2.0 * n_dot_l * N - L;", "vec3 R = 2.0 * n_dot_l * N + L;"),
        (
            LP,
            "R = 2.0 * n_dot_l[..., None] * N[..., None, :] - L",
            "R = 2.0 * n_dot_l[..., None] * N[..., None, :] + L",
        ),
    ),
    M(
        "lighting",
        "both",
        "specular: [N.L > 0] gate dropped",
        ANALYTIC,
        (LG, "if (n_dot_l <= EPS_COS) continue;", ""),
        (LP, "on = lit & (n_dot_l > EPS_COS) & seen", "on = lit & seen"),
    ),
    M(
        "lighting",
        "both",
        "specular: ks for kd",
        ANALYTIC,
        (LG, "return ks * total;", "return kd * total;"),
        (LP, "return np.asarray(ks) * (w @ I0)", "return np.asarray(kd) * (w @ I0)"),
    ),
    M(
        "lighting",
        "both",
        "ambient: kd for ka",
        ANALYTIC,
        (LG, "ambient_light(ka, u_ambient_intensity)", "ambient_light(kd, u_ambient_intensity)"),
        (LP, "color = color + ambient(ka, Ia)", "color = color + ambient(kd, Ia)"),
    ),
    M(
        "lighting",
        "both",
        "blinn: H from L - V",
        ANALYTIC + ("tests/test_parity.py",),
        (
            LG,
            "float factor = phong_factor(N, safe_normalize(L + V), ncoeff);",
            "float factor = phong_factor(N, safe_normalize(L - V), ncoeff);",
        ),
        (
            LP,
            "factor = phong_factor(Nl, safe_normalize(L + Vl), ncoeff)  # (N.H)^n\n"
            "    else:\n        R",
            "factor = phong_factor(Nl, safe_normalize(L - Vl), ncoeff)  # (N.H)^n\n"
            "    else:\n        R",
        ),
    ),
    M(
        "lighting",
        "both",
        "phong_factor: series switch at 0.1",
        ANALYTIC,
        (LG, "x < 0.01 ?", "x < 0.1 ?"),
        (LP, "x < 0.01,", "x < 0.1,"),
    ),
    M(
        "lighting",
        "both",
        "phong_factor: series 1/3 as 1/4",
        ANALYTIC,
        (LG, "1.0 / 3.0 + 0.25 * x", "1.0 / 4.0 + 0.25 * x"),
        (LP, "1.0 / 3.0 + 0.25 * x", "1.0 / 4.0 + 0.25 * x"),
    ),
    M(
        "lights",
        "both",
        "sun: L = +D",
        ANALYTIC,
        (LG, "vec3 L = -u_directional_direction[i];", "vec3 L = u_directional_direction[i];"),
        (LP, "L = np.broadcast_to(-D,", "L = np.broadcast_to(D,"),
    ),
    M(
        "lights",
        "both",
        "spot: cos(theta) from L, not -L",
        ANALYTIC,
        (LG, "cone_factor(dot(-L, u_spot_direction[i])", "cone_factor(dot(L, u_spot_direction[i])"),
        (
            LP,
            'cone_factor(np.einsum("...lj,lj->...l", -L, D)',
            'cone_factor(np.einsum("...lj,lj->...l", L, D)',
        ),
    ),
    M(
        "lights",
        "both",
        "spot: band as outer - inner",
        ANALYTIC,
        (LG, "float band = cos_cone.x - cos_cone.y;", "float band = cos_cone.y - cos_cone.x;"),
        (LP, "band = cos_inner - cos_outer", "band = cos_outer - cos_inner"),
    ),
    M(
        "lights",
        "both",
        "spot: hard edge at > outer",
        ANALYTIC,
        (
            LG,
            "return cos_theta >= cos_cone.y ? 1.0 : 0.0;",
            "return cos_theta > cos_cone.y ? 1.0 : 0.0;",
        ),
        (
            LP,
            "hard = np.where(cos_theta >= cos_outer, 1.0, 0.0)",
            "hard = np.where(cos_theta > cos_outer, 1.0, 0.0)",
        ),
    ),
    M(
        "lights",
        "both",
        "spot: no attenuation",
        ANALYTIC,
        (
            LG,
            "total += attenuation_factor(d) * cone * u_spot_intensity[i]",
            "total += cone * u_spot_intensity[i]",
        ),
        (
            LP,
            "w = np.where(lit, attenuation_factor(d, attenuation) * cone, 0.0)",
            "w = np.where(lit, cone, 0.0)",
        ),
    ),
    M(
        "lights",
        "both",
        "casters: specular with kd",
        ANALYTIC,
        (
            LG,
            "color += ks * phong_factor(2.0 * n_dot_l * N - L, V, u_ncoeff);",
            "color += kd * phong_factor(2.0 * n_dot_l * N - L, V, u_ncoeff);",
        ),
        (
            LP,
            "color = color + np.asarray(ks)[..., None, :]",
            "color = color + np.asarray(kd)[..., None, :]",
        ),
    ),
    M(
        "textures",
        "both",
        "texture rows not flipped (top for bottom)",
        TEX,
        (
            "glshade/gl/renderer.py",
            "rgba[:, :, :3] = texture.image[::-1]",
            "rgba[:, :, :3] = texture.image",
        ),
        (
            "glshade/reference/texture.py",
            "texels = texture.image.astype(np.float64)[::-1]",
            "texels = texture.image.astype(np.float64)",
        ),
    ),
    M(
        "textures",
        "both",
        "texture wrap: u's mode for v and v's for u",
        TEX,
        (
            "glshade/gl/renderer.py",
            'gl_texture.repeat_x = texture.wrap[0] == "repeat"',
            'gl_texture.repeat_x = texture.wrap[1] == "repeat"',
        ),
        (
            "glshade/gl/renderer.py",
            'gl_texture.repeat_y = texture.wrap[1] == "repeat"',
            'gl_texture.repeat_y = texture.wrap[0] == "repeat"',
        ),
        (
            "glshade/reference/texture.py",
            "wrap_index(i0 + k, cols, texture.wrap[0])",
            "wrap_index(i0 + k, cols, texture.wrap[1])",
        ),
        (
            "glshade/reference/texture.py",
            "wrap_index(j0 + k, rows, texture.wrap[1])",
            "wrap_index(j0 + k, rows, texture.wrap[0])",
        ),
    ),
    M(
        "budget",
        "both",
        "budget: Phong where error >= max_error",
        BUDGET,
        (
            "glshade/gl/renderer.py",
            "phong = error > opts.max_error",
            "phong = error >= opts.max_error",
        ),
        (
            "glshade/reference/render.py",
            "mask = error > opts.max_error",
            "mask = error >= opts.max_error",
        ),
    ),
    M(
        "budget",
        "both",
        "estimate: the last point, not the largest",
        BUDGET,
        (
            "shaders/estimate.frag",
            "error = max(error, max(d.x, max(d.y, d.z)));",
            "error = max(d.x, max(d.y, d.z));",
        ),
        (
            "glshade/prepare.py",
            "return np.abs(phong - gouraud).reshape(T, -1).max(axis=1)",
            "return np.abs(phong - gouraud).reshape(T, len(at), 3)[:, -1].max(axis=1)",
        ),
    ),
    # ---- lights, cameras, poses: one decision feeds both renderers ---------------------
    M(
        "lights",
        "order",
        "spot cos: outer, inner",
        ANALYTIC,
        (
            "glshade/scene.py",
            "np.cos(np.radians([self.inner, self.outer]))",
            "np.cos(np.radians([self.outer, self.inner]))",
        ),
    ),
    M(
        "camera",
        "off-by-one",
        "OpenCV: cx without the half pixel",
        CAMERA + SCENES,
        (
            "glshade/camera.py",
            "            K[0, 2] + 0.5,\n            K[1, 2] + 0.5,",
            "            K[0, 2],\n            K[1, 2] + 0.5,",
        ),
    ),
    M(
        "camera",
        "order",
        "OpenCV: centre -R t (not -R^T t)",
        CAMERA + SCENES,
        ("glshade/camera.py", "centre = -R.T @ t", "centre = -R @ t"),
    ),
    M(
        "camera",
        "sign",
        "OpenCV: y not flipped",
        CAMERA + SCENES,
        (
            "glshade/camera.py",
            "rotation = R * np.array([[1.0], [-1.0], [1.0]])  # OpenCV",
            "rotation = R * np.array([[1.0], [1.0], [1.0]])  # OpenCV",
        ),
    ),
    M(
        "camera",
        "off-by-one",
        "opencv(): K's cx with the half pixel",
        CAMERA + BOP,
        ("glshade/camera.py", "[self.fx, 0.0, self.cx - 0.5]", "[self.fx, 0.0, self.cx]"),
    ),
    M(
        "camera",
        "order",
        "projection: row = cy + fy y/z",
        CAMERA,
        (
            "glshade/camera.py",
            "row = (camera.cy - shift) - camera.fy * y",
            "row = (camera.cy - shift) + camera.fy * y",
        ),
    ),
    M(
        "scene",
        "order",
        "pose: vertices by R, not R^T (row vectors)",
        ("tests/test_objects.py", "tests/test_scene.py"),
        (
            "glshade/scene.py",
            "return v if self.identity else v @ self.pose[:3, :3].T + self.pose[:3, 3]",
            "return v if self.identity else v @ self.pose[:3, :3] + self.pose[:3, 3]",
        ),
    ),
    M(
        "batch",
        "order",
        "worker: view pose after the object's pose",
        SCENES,
        (
            "glshade/batch/worker.py",
            "placed = obj.pose if pose is None else np.asarray(pose, float) @ obj.pose",
            "placed = obj.pose if pose is None else obj.pose @ np.asarray(pose, float)",
        ),
    ),
    # ---- textures and loaders ----------------------------------------------------------
    M(
        "textures",
        "off-by-one",
        "texel centres at i / size",
        TEX,
        ("glshade/reference/texture.py", "x = coord * size - 0.5", "x = coord * size"),
    ),
    M(
        "textures",
        "guard",
        "clamp wrapping as repeat",
        TEX,
        (
            "glshade/reference/texture.py",
            'np.mod(i, size) if mode == "repeat" else np.clip(i, 0, size - 1)',
            "np.mod(i, size)",
        ),
    ),
    M(
        "textures",
        "threshold",
        "sRGB: linear segment below 0.04045 only",
        TEX + LOADERS,
        ("glshade/scene.py", "np.where(t <= 0.04045, t / 12.92", "np.where(t < 0.04045, t / 12.92"),
    ),
    M(
        "textures",
        "constant",
        "sRGB: gamma 2.2",
        TEX + LOADERS,
        ("glshade/scene.py", "((t + 0.055) / 1.055) ** 2.4", "((t + 0.055) / 1.055) ** 2.2"),
    ),
    M(
        "loaders",
        "order",
        "glTF: v not flipped to bottom-left",
        LOADERS,
        (
            "glshade/loaders.py",
            "uv = np.stack([st_[:, 0], 1.0 - st_[:, 1]], axis=1)",
            "uv = np.stack([st_[:, 0], st_[:, 1]], axis=1)",
        ),
    ),
    M(
        "loaders",
        "constant",
        "glTF: kd = 0.5 c",
        LOADERS,
        (
            "glshade/loaders.py",
            "ka=0.5 * rgb, kd=0.75 * rgb, ks=rgb",
            "ka=0.5 * rgb, kd=0.5 * rgb, ks=rgb",
        ),
    ),
    M(
        "loaders",
        "off-by-one",
        "MTL: one value kept for r only",
        LOADERS,
        (
            "glshade/loaders.py",
            "(rgb * 3)[:3] if len(rgb) == 1 else rgb",
            "(rgb + [0.0, 0.0])[:3] if len(rgb) == 1 else rgb",
        ),
    ),
    M(
        "loaders",
        "order",
        "glTF: strided accessor read as packed",
        LOADERS + UNTRUSTED,
        ("glshade/loaders.py", "stride = stride or item", "stride = item"),
    ),
    # ---- BOP ---------------------------------------------------------------------------
    M(
        "bop",
        "off-by-one",
        "bbox width without + 1",
        BOP,
        (
            "glshade/bop.py",
            "return [x, y, int(cols.max()) - x + 1, int(rows.max()) - y + 1]",
            "return [x, y, int(cols.max()) - x, int(rows.max()) - y + 1]",
        ),
    ),
    M(
        "bop",
        "order",
        "R_m2c as pose R_w2c",
        BOP,
        ("glshade/bop.py", "R_m2c = R_w2c @ pose[:3, :3]", "R_m2c = pose[:3, :3] @ R_w2c"),
    ),
    M(
        "bop",
        "order",
        "t_m2c scaled before the camera's t",
        BOP,
        (
            "glshade/bop.py",
            "t_m2c = (R_w2c @ pose[:3, 3] + t_w2c) * mm_per_unit",
            "t_m2c = R_w2c @ pose[:3, 3] * mm_per_unit + t_w2c",
        ),
    ),
    M(
        "bop",
        "oracle",
        "visible mask of the next object",
        BOP,
        ("glshade/bop.py", "seen = image.object_id == k", "seen = image.object_id == k + 1"),
    ),
    M(
        "bop",
        "oracle",
        "visib_fract as visible / all of the scene",
        BOP,
        (
            "glshade/bop.py",
            '"visib_fract": n_visib / n_all if n_all else 0.0',
            '"visib_fract": n_visib / max(n_all, n_visib + 1) if n_all else 0.0',
        ),
    ),
    M(
        "bop",
        "threshold",
        "depth refused at 65535 itself",
        BOP,
        ("glshade/bop.py", "if depth.max(initial=0) > 65535:", "if depth.max(initial=0) >= 65535:"),
    ),
    M(
        "bop",
        "constant",
        "depth floored, not rounded",
        BOP,
        (
            "glshade/bop.py",
            "depth = np.rint(depth_mm / depth_scale)",
            "depth = np.floor(depth_mm / depth_scale)",
        ),
    ),
    # ---- batch: run, worker, journal ---------------------------------------------------
    M(
        "batch",
        "guard",
        "a frame done when any output is whole",
        JOURNAL,
        (
            "glshade/batch/run.py",
            "return all(output_whole(p) for p in job.outputs(view))",
            "return any(output_whole(p) for p in job.outputs(view))",
        ),
    ),
    M(
        "batch",
        "off-by-one",
        "PNG's end read one byte early",
        JOURNAL,
        (
            "glshade/batch/run.py",
            "fh.seek(max(size - len(_PNG_END), 0))",
            "fh.seek(max(size - len(_PNG_END) - 1, 0))",
        ),
    ),
    M(
        "batch",
        "threshold",
        "NPY whole when at least its size",
        JOURNAL,
        (
            "glshade/batch/run.py",
            "return fh.tell() + int(np.prod(shape)) * dtype.itemsize == size",
            "return fh.tell() + int(np.prod(shape)) * dtype.itemsize <= size",
        ),
    ),
    M(
        "batch",
        "guard",
        "a record without a digest counts as changed",
        JOURNAL,
        ("glshade/batch/run.py", "not in (None, job.digest)", "not in (job.digest,)"),
    ),
    M(
        "batch",
        "flip",
        "failed records counted done",
        JOURNAL,
        (
            "glshade/batch/run.py",
            'for r in records if r.get("status") == "done"',
            'for r in records if r.get("status") != "skipped"',
        ),
    ),
    M(
        "batch",
        "off-by-one",
        "shard i takes i + 1's end",
        ("tests/test_batch_manifest.py", "tests/test_batch.py", "-k", "shard or views"),
        (
            "glshade/batch/manifest.py",
            "return total * i // n, total * (i + 1) // n",
            "return total * i // n, total * (i + 1) // n + 1",
        ),
    ),
    M(
        "batch",
        "threshold",
        "iter_frames stops a job early",
        ("tests/test_batch_manifest.py", "tests/test_batch.py", "-k", "shard or views"),
        (
            "glshade/batch/manifest.py",
            "for v in range(max(lo - offset, 0), min(hi - offset, n)):",
            "for v in range(max(lo - offset, 0), min(hi - offset, n - 1)):",
        ),
    ),
    M(
        "batch",
        "constant",
        "png16 floored, not rounded",
        BATCH,
        (
            "glshade/batch/worker.py",
            "np.rint(np.clip(color, 0.0, 1.0) * 65535.0)",
            "np.floor(np.clip(color, 0.0, 1.0) * 65535.0)",
        ),
    ),
    M(
        "batch",
        "off-by-one",
        "journal: torn line cut keeps its newline",
        JOURNAL,
        (
            "glshade/batch/journal.py",
            "start, tail = start + cut + 1, tail[cut + 1 :]",
            "start, tail = start + cut, tail[cut:]",
        ),
    ),
    M(
        "batch",
        "guard",
        "journal: a bool view accepted",
        JOURNAL,
        (
            "glshade/batch/journal.py",
            "if value is not None and (not isinstance(value, kind) or isinstance(value, bool)):",
            "if value is not None and not isinstance(value, kind):",
        ),
    ),
    M(
        "batch",
        "oracle",
        "summary: skipped frames counted missing",
        BATCH,
        (
            "glshade/batch/tally.py",
            "return self.frames - self.done - self.skipped - self.failed_frames",
            "return self.frames - self.done - self.failed_frames",
        ),
    ),
    M(
        "batch",
        "flip",
        "an interrupted run exits 1",
        BATCH,
        ("glshade/batch/tally.py", "            return 130\n", "            return 1\n"),
    ),
    # ---- budget ------------------------------------------------------------------------
    M(
        "budget",
        "guard",
        "estimate at the corners' centroid for a vertex lighting point",
        BUDGET,
        (
            "glshade/prepare.py",
            '    if options.lighting_point == "centroid":\n        P = np.repeat',
            '    if options.lighting_point != "centroid":\n        P = np.repeat',
        ),
    ),
    M(
        "budget",
        "oracle",
        "worst estimate over the Phong faces",
        BUDGET,
        (
            "glshade/gl/renderer.py",
            "worst = max(worst, float(error[~phong].max(initial=0.0)))",
            "worst = max(worst, float(error[phong].max(initial=0.0)))",
        ),
    ),
    # ---- limits ------------------------------------------------------------------------
    M(
        "limits",
        "threshold",
        "a value equal to its limit refused",
        UNTRUSTED,
        ("glshade/limits.py", "        if value > limit:\n", "        if value >= limit:\n"),
    ),
    M(
        "limits",
        "threshold",
        "zero accessor refused at the maximum itself",
        UNTRUSTED,
        ("glshade/limits.py", "if count > ZERO_ACCESSOR_MAX:", "if count >= ZERO_ACCESSOR_MAX:"),
    ),
    M(
        "limits",
        "off-by-one",
        "accessor end without the last element",
        UNTRUSTED,
        (
            "glshade/limits.py",
            "end = offset + stride * (count - 1) + item if count else 0",
            "end = offset + stride * (count - 1) if count else 0",
        ),
    ),
    M(
        "limits",
        "threshold",
        "GLB chunk header: 20 bytes + length accepted past the end",
        UNTRUSTED,
        (
            "glshade/limits.py",
            'if kind != b"JSON" or 20 + length > len(data):',
            'if kind != b"JSON" or 20 + length > len(data) + 1:',
        ),
    ),
    M(
        "limits",
        "off-by-one",
        "JSON depth counted from 0",
        UNTRUSTED,
        (
            "glshade/limits.py",
            "deepest, stack = 0, [(value, 1)]",
            "deepest, stack = 0, [(value, 0)]",
        ),
    ),
    # ---- check, mistakes, grade ----------------------------------------------------------
    M(
        "check",
        "threshold",
        "a pixel at the absolute tolerance fails",
        CHECK,
        (
            "glshade/check.py",
            "bad = both & ((d.max(axis=2) > tol.absolute) | (lsb > tol.lsb))",
            "bad = both & ((d.max(axis=2) >= tol.absolute) | (lsb > tol.lsb))",
        ),
    ),
    M(
        "check",
        "threshold",
        "a pixel at the LSB tolerance fails",
        CHECK,
        (
            "glshade/check.py",
            "bad = both & ((d.max(axis=2) > tol.absolute) | (lsb > tol.lsb))",
            "bad = both & ((d.max(axis=2) > tol.absolute) | (lsb >= tol.lsb))",
        ),
    ),
    M(
        "check",
        "threshold",
        "the pixel budget itself fails",
        CHECK,
        (
            "glshade/check.py",
            "return failing <= tol.pixel_budget, figures",
            "return failing < tol.pixel_budget, figures",
        ),
    ),
    M(
        "check",
        "oracle",
        "coverage mismatches not counted",
        CHECK,
        (
            "glshade/check.py",
            "failing = int(bad.sum()) + int(coverage.sum())",
            "failing = int(bad.sum())",
        ),
    ),
    M(
        "check",
        "guard",
        "edge allowance over the whole image",
        CHECK,
        ("glshade/check.py", "    return ok & edge\n", "    return ok\n"),
    ),
    M(
        "mistakes",
        "swap",
        "the mistake's NumPy twin without the clamp",
        MISTAKES,
        (
            "glshade/mistakes.py",
            '{"diffuse_light": _diffuse(clamp=False)}',
            '{"diffuse_light": _diffuse()}',
        ),
    ),
    M(
        "mistakes",
        "swap",
        "reflection sign's twin with the right sign",
        MISTAKES,
        (
            "glshade/mistakes.py",
            '{"specular_light": _specular(reflect_sign=-1.0)}',
            '{"specular_light": _specular()}',
        ),
    ),
    M(
        "grade",
        "oracle",
        "rubric: unweighted mean",
        GRADE,
        (
            "glshade/grade.py",
            "return sum(w * v for w, v in kept) / total if total > 0 else None",
            "return sum(v for _, v in kept) / len(kept) if total > 0 else None",
        ),
    ),
    M(
        "grade",
        "constant",
        "score rounded to whole points",
        GRADE,
        (
            "glshade/grade.py",
            "return 0.0 if value is None else round(100.0 * value, 1)",
            "return 0.0 if value is None else float(round(100.0 * value))",
        ),
    ),
    M(
        "grade",
        "swap",
        "a group scored by its best case",
        GRADE,
        (
            "glshade/grade.py",
            "return sum(got) / len(got) if got else None",
            "return max(got) if got else None",
        ),
    ),
    # ---- seed ----------------------------------------------------------------------------
    M(
        "seed",
        "threshold",
        "MATLAB's round: halves towards zero",
        SEED,
        (
            "glshade/reference/seedscan.py",
            "return t + np.sign(v) * (np.abs(v - t) >= 0.5)",
            "return t + np.sign(v) * (np.abs(v - t) > 0.5)",
        ),
    ),
    M(
        "seed",
        "off-by-one",
        "snap: ceil for floor on rows",
        SEED,
        (
            "glshade/seed.py",
            "x = np.where(front, np.floor(row), 0.0)",
            "x = np.where(front, np.ceil(row), 0.0)",
        ),
    ),
    # ---- shadows (SPEC section 14): the lookup in both languages, the tiles, the sum ------
    M(
        "shadows",
        "both",
        "no constant bias (the slope term alone)",
        SHADOWS,
        (
            "shaders/shadow.glsl",
            "u_shadow_bias.x * texel * (1.0 + 0.5 * float(SHADOW_KERNEL + 1) * slope)",
            "u_shadow_bias.x * texel * (0.0 + 0.5 * float(SHADOW_KERNEL + 1) * slope)",
        ),
        (
            "glshade/reference/shadow.py",
            "maps.bias * texel * (1.0 + 0.5 * (k + 1) * slope)",
            "maps.bias * texel * (0.0 + 0.5 * (k + 1) * slope)",
        ),
    ),
    M(
        "shadows",
        "both",
        "cube faces: -x looked up in +x",
        SHADOWS,
        (
            "shaders/shadow.glsl",
            "if (a.x >= a.y && a.x >= a.z) return v.x >= 0.0 ? 0 : 1;",
            "if (a.x >= a.y && a.x >= a.z) return 0;",
        ),
        (
            "glshade/reference/shadow.py",
            "    negative = v[np.arange(len(v)), axis] < 0.0\n",
            "    negative = (v[np.arange(len(v)), axis] < 0.0) & (axis != 0)\n",
        ),
    ),
    M(
        "shadows",
        "both",
        "the normal offset along -N",
        SHADOWS,
        (
            "shaders/shadow.glsl",
            "vec4 h = T * vec4(P + N * (u_shadow_bias.y * texel), 1.0);",
            "vec4 h = T * vec4(P - N * (u_shadow_bias.y * texel), 1.0);",
        ),
        (
            "glshade/reference/shadow.py",
            "Q = P + N * (maps.normal_offset * texel)[:, None]",
            "Q = P - N * (maps.normal_offset * texel)[:, None]",
        ),
    ),
    M(
        "shadows",
        "guard",
        "ambient shadowed too",
        SHADOWS,
        (
            "glshade/lighting.py",
            'color = phong_light(P, N, ka, kd, ks, **{**light, **none, "terms": terms & {',
            'color = 0.0 * phong_light(P, N, ka, kd, ks, **{**light, **none, "terms": terms & {',
        ),
    ),
    M(
        "shadows",
        "sign",
        "a sun's map fitted without its padding",
        SHADOWS,
        (
            "glshade/shadows.py",
            "half = max(float((hi - lo)[:2].max()) / 2.0, 1e-12) * (1.0 + FIT_PAD)",
            "half = max(float((hi - lo)[:2].max()) / 2.0, 1e-12) * (1.0 - FIT_PAD)",
        ),
    ),
    # ---- image ---------------------------------------------------------------------------
    M(
        "image",
        "constant",
        "to_uint8 truncates",
        ("tests/test_image_protocol.py", "tests/test_io.py"),
        ("glshade/image.py", "np.rint(np.clip(", "np.floor(np.clip("),
    ),
]
