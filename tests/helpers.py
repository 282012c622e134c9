"""Scene builders shared by the tests."""

from __future__ import annotations

import numpy as np

import glshade
from glshade import lighting


def patch_scene(P, N, C, S, I0, ka=0.2, kd=0.5, ks=0.7, ncoeff=8.0, Ia=1.0, size=16):
    """A large triangle through P with normal N, seen from C looking at P.

    Flat shading lights it once, at its centroid P with its face normal N, so every
    covered pixel holds exactly the lighting equation's value at (P, N).
    """
    P, N, C = (np.asarray(x, dtype=np.float64) for x in (P, N, C))
    N = N / np.linalg.norm(N)
    a = np.cross(N, [1.0, 0.0, 0.0])
    if np.linalg.norm(a) < 0.5:
        a = np.cross(N, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(N, a)
    r = 10.0 * np.linalg.norm(C - P)
    angles = np.radians([90.0, 210.0, 330.0])
    verts = P + r * (np.cos(angles)[:, None] * a + np.sin(angles)[:, None] * b)
    mesh = glshade.Mesh(verts, [[0, 1, 2]], glshade.Material(ka, kd, ks, ncoeff))
    view = P - C
    up = np.cross(view, [0.0, 0.0, 1.0])
    up = [0.0, 0.0, 1.0] if np.linalg.norm(up) > 1e-6 * np.linalg.norm(view) else [0.0, 1.0, 0.0]
    camera = glshade.Camera.look_at(C, P, up, 2.0, 1.0, 1.0, size, size)
    lights = [
        glshade.PointLight(s, i)
        for s, i in zip(np.reshape(S, (-1, 3)), np.reshape(I0, (-1, 3)), strict=True)
    ]
    return glshade.Scene(mesh=mesh, camera=camera, lights=lights, Ia=Ia, bC=(0.0, 0.0, 0.0))


def shade_numpy(scene, terms="all", attenuation=None, **_):
    """The lighting equation at the patch's centroid, from glshade.lighting."""
    m = scene.mesh
    P = m.vertices.mean(axis=0)
    n = np.cross(m.vertices[1] - m.vertices[0], m.vertices[2] - m.vertices[0])
    N = n / np.linalg.norm(n)
    opts = glshade.RenderOptions(terms=terms)
    return lighting.phong_light(
        P,
        N,
        m.material.ka,
        m.material.kd,
        m.material.ks,
        Ia=scene.Ia,
        C=scene.camera.position,
        ncoeff=m.material.ncoeff,
        S=scene.S,
        I0=scene.I0,
        terms=opts.terms,
        attenuation=attenuation,
    )


def shade_gl(renderer):
    """The same value read back from a flat-shaded GPU render of the patch."""

    def shade(scene, terms="all", attenuation=None, **_):
        kwargs = {}
        if attenuation is not None:
            kwargs = {"attenuation": "quadratic", "attenuation_coeffs": attenuation}
        image = renderer.render(scene, shading="flat", terms=terms, **kwargs)
        assert image.mask.all(), "the patch must cover the whole image"
        c = image.color.reshape(-1, 3)
        assert np.ptp(c, axis=0).max() == 0.0, "flat shading must be constant"
        return c[0].astype(np.float64)

    return shade


def wait_for_done_frames(journal, n, process, guard=600.0):
    """Block until the batch's journal (its results file) records ``n`` frames done: the
    event the batch itself writes, after each frame's outputs are whole in place (so
    the test never depends on how fast the machine renders). Fails when the process
    exits first, or after ``guard`` seconds (a hang, not a slow machine: nothing is
    asserted about the time taken)."""
    import json
    import time
    from pathlib import Path

    journal = Path(journal)
    t0 = time.monotonic()
    while True:
        text = journal.read_text() if journal.is_file() else ""
        lines = text.split("\n")[:-1]  # the last, if unterminated, is still being written
        done = sum(json.loads(x).get("status") == "done" for x in lines if x.strip())
        if done >= n:
            return done
        if process.poll() is not None:
            raise AssertionError(f"the batch exited ({process.returncode}) after {done} frames")
        if time.monotonic() - t0 > guard:
            raise AssertionError(f"hung: {done} of {n} frames recorded in {guard:g} s")
        time.sleep(0.05)
