"""The arrays a render returns: C-contiguous (row 0 at the top, flipped at readback), so
that torch and DLPack take them with no copy, and ``out=`` reuses their memory.

torch itself is not installed for these tests: the only wheel the test machines reach is
its CUDA build (554 MB and some GB of CUDA libraries). ``torch.from_numpy`` refuses an
array with a negative stride (what the flipped view was) and takes any other without a
copy; numpy's own DLPack (``np.from_dlpack``) stands in for the rest."""

from __future__ import annotations

import numpy as np
import pytest

import glshade
from glshade.reference import render_reference
from tests.test_objects import posed_scene

NAMES = ("color", "depth", "mask", "object_id", "normals")


def arrays_of(image: glshade.Image) -> dict[str, np.ndarray]:
    return {n: getattr(image, n) for n in NAMES if getattr(image, n) is not None}


def images(renderer) -> dict[str, glshade.Image]:
    """Each path a frame comes back by: the GL renderer's (one sample, MSAA with extras,
    the seed's preset, a distorted camera), the reference's."""
    scene = posed_scene(3)
    both = ("object_id", "normals")
    duck_like = glshade.demo_scene(30, 40)
    return {
        "gl": renderer.render(scene, outputs=both),
        "gl msaa": renderer.render(scene, outputs=both, samples=4),
        "gl seed": renderer.render(duck_like, preset="seed"),
        "reference": render_reference(scene, outputs=both),
        "reference seed": render_reference(duck_like, preset="seed"),
    }


def test_every_output_is_c_contiguous_and_dlpack_shares_it(renderer):
    for path, image in images(renderer).items():
        for name, array in arrays_of(image).items():
            assert array.flags.c_contiguous, (path, name)
            assert array.strides[0] > 0, (path, name)  # row 0 at the top, not a view
            shared = np.from_dlpack(array)
            assert np.shares_memory(shared, array), (path, name)
    pixels = renderer.render_uint8(posed_scene(3))
    assert pixels.flags.c_contiguous and pixels.shape[2] == 3


def test_dlpack_takes_the_arrays_with_no_copy_and_no_negative_stride(renderer):
    """What torch.from_numpy asks of an array: no negative stride (the flipped view of
    the readback had one); then a consumer's writes land in the Image's memory."""
    image = renderer.render(posed_scene(3), outputs=("object_id", "normals"))
    for name, array in arrays_of(image).items():
        assert all(s > 0 for s in array.strides), name
        taken = np.from_dlpack(array)
        assert taken.ctypes.data == array.ctypes.data and taken.strides == array.strides, name
    before = float(image.color[5, 7, 0])
    np.from_dlpack(image.color)[5, 7, 0] += 1.0  # a write through the consumer lands here
    assert image.color[5, 7, 0] == np.float32(before + 1.0)


def test_out_reuses_every_array_and_gives_a_fresh_frame(renderer):
    scene = posed_scene(3)
    moved = scene.replace(lights=[glshade.PointLight([3.0, -3.0, 0.5])])
    kw = dict(outputs=("object_id", "normals"))
    for samples in (1, 4):
        held = renderer.render(scene, samples=samples, **kw)
        memory = {n: a.ctypes.data for n, a in arrays_of(held).items()}
        assert set(memory) == set(NAMES)
        for s in (moved, scene.replace(camera=scene.camera.with_resolution(64, 80)), moved):
            if s.camera.rows != scene.camera.rows:
                with pytest.raises(ValueError, match="^out: its color is float32"):
                    renderer.render(s, out=held, samples=samples, **kw)
                continue
            again = renderer.render(s, out=held, samples=samples, **kw)
            assert again is held
            fresh = renderer.render(s, samples=samples, **kw)
            for name, array in arrays_of(held).items():
                assert array.ctypes.data == memory[name], name  # the same memory
                assert np.array_equal(array, getattr(fresh, name)), name
    pixels = renderer.render_uint8(scene)
    again = renderer.render_uint8(moved, out=pixels)
    assert again is pixels and np.array_equal(pixels, renderer.render_uint8(moved))


def test_a_wrong_out_is_refused_naming_it(renderer):
    scene = posed_scene(2)
    image = renderer.render(scene)
    rows, cols = scene.camera.rows, scene.camera.cols
    wrong = {
        "a colour of float64": image.__class__(
            image.color.astype(np.float64), image.mask, image.depth
        ),
        "a flipped colour": image.__class__(image.color[::-1], image.mask, image.depth),
        "a read-only depth": image.__class__(
            image.color, image.mask, np.broadcast_to(np.float32(0), (rows, cols))
        ),
        "an int mask": image.__class__(image.color, image.mask.astype(np.int32), image.depth),
        "object ids of int64": image.__class__(
            image.color, image.mask, image.depth, object_id=np.zeros((rows, cols), np.int64)
        ),
    }
    for what, out in wrong.items():
        with pytest.raises(ValueError, match="^out: its (color|depth|mask|object_id) is "):
            renderer.render(scene, out=out, outputs=("object_id",))
            pytest.fail(what)
    with pytest.raises(ValueError, match="^out: expected a glshade.Image"):
        renderer.render(scene, out=image.color)
    with pytest.raises(ValueError, match="^out: float32 "):
        renderer.render_uint8(scene, out=image.color)
    with pytest.raises(ValueError, match=r"^out: uint8 \(4, 4, 3\); .* shape \(120, 160, 3\)"):
        renderer.render_uint8(scene, out=np.zeros((4, 4, 3), np.uint8))


def test_the_batch_worker_renders_into_earlier_frames_arrays(tmp_path, renderer):
    """A worker's frames go into HELD_IMAGES Images in turn (the writer thread may still
    hold the frames just before): the same memory every HELD_IMAGES frames, the values
    a fresh render's, for the files layout (an Image) and the BOP layout (its ids)."""
    import trimesh

    from glshade.batch import parse_job
    from glshade.batch.worker import HELD_IMAGES, WRITES_BEHIND, frame_scene, load_job
    from glshade.batch.worker import render_frame as worker_frame
    from glshade.demo import icosphere

    assert HELD_IMAGES > WRITES_BEHIND + 1  # those being written, and the one rendered
    v, f = icosphere(2)
    trimesh.Trimesh(v * 0.7, f, process=False).export(tmp_path / "ball.ply")
    views = 2 * HELD_IMAGES + 1
    base = {
        "id": "reuse",
        "objects": [
            {"mesh": "ball.ply", "pose": {"R": np.eye(3).tolist(), "t": [-1, 0, 0]}},
            {"mesh": "ball.ply", "pose": {"R": np.eye(3).tolist(), "t": [1, 0.3, 0]}},
        ],
        "cameras": {"orbit": {"views": views, "elevation": [10, 40], "random": 1}},
        "size": [24, 32],
        "formats": ["png", "depth", "object_id"],
        "output": "frames/{view:04d}.png",
    }
    bop_job = {**base, "layout": "bop", "output": "bop"}
    bop_job.pop("formats")
    bop_job["bop"] = {"depth_scale": 1.0, "mm_per_unit": 100.0}
    for entry, ids_of in ((base, lambda r: r.object_id), (bop_job, lambda r: r["object_id"])):
        job = parse_job(entry, 0, manifest=tmp_path / "jobs.jsonl")
        loaded = load_job(job.source, {})
        cache: dict = {}
        memory = []
        for v in range(views):
            scene = frame_scene(loaded.scene, job.source, job.views[v], loaded)
            result = worker_frame(renderer, job, scene, loaded.ids, None, cache)
            fresh = worker_frame(renderer, job, scene, loaded.ids)
            ids = ids_of(result)
            assert np.array_equal(ids, ids_of(fresh)), (entry["id"], v)
            memory.append(ids.ctypes.data)
            if v >= HELD_IMAGES:
                assert memory[v] == memory[v - HELD_IMAGES], v  # reused
        assert len(set(memory)) == HELD_IMAGES  # and never one a writer may still hold


@pytest.mark.parametrize("reversed_z", [True, False])
@pytest.mark.parametrize("samples", [1, 4])
def test_the_extras_are_cleared_between_frames(reversed_z, samples):
    """object_id and normals are cleared with the colour and depth, in the frame's own
    framebuffer and scissor: a frame of fewer objects after one of more keeps none of the
    first frame's ids or normals, under either depth convention, one sample or four."""
    both = ("object_id", "normals")
    many, few = posed_scene(4), posed_scene(2)
    with glshade.Renderer(reversed_z=reversed_z) as renderer:
        first = renderer.render(many, outputs=both, samples=samples)
        after = renderer.render(few, outputs=both, samples=samples)
    with glshade.Renderer(reversed_z=reversed_z) as fresh:
        alone = fresh.render(few, outputs=both, samples=samples)
    assert (first.object_id > 2).any()  # the first frame drew objects the second lacks
    assert after.object_id.max() <= 2
    np.testing.assert_array_equal(after.object_id, alone.object_id)
    np.testing.assert_array_equal(after.normals, alone.normals)
    np.testing.assert_array_equal(after.color, alone.color)
