"""A BOP scene written by glshade.bop, read back by the format's own definitions: model
points projected with cam_K and cam_R_m2c / cam_t_m2c land in their object's mask, and
depth times depth_scale is the rendered depth in mm."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image as PILImage

import glshade
from glshade import bop
from glshade.compose import make_scene

from .test_objects import posed_objects, posed_scene

MM_PER_UNIT = 100.0  # scene units are decimetres


def dilate(mask: np.ndarray) -> np.ndarray:
    out = mask.copy()
    for axis in (0, 1):
        for shift in (1, -1):
            out |= np.roll(mask, shift, axis=axis)
    return out


@pytest.fixture(scope="module")
def written(tmp_path_factory, _session_renderer):
    root = tmp_path_factory.mktemp("bop") / "000001"
    scene = posed_scene(4)
    records = {}
    for im_id, angle in enumerate((0.0, 25.0)):
        c = scene.camera
        turn = np.radians(angle)
        R = np.array([[np.cos(turn), -np.sin(turn), 0], [np.sin(turn), np.cos(turn), 0], [0, 0, 1]])
        camera = glshade.Camera(R @ c.position, c.rotation @ R.T, c.fx, c.fy, c.cx, c.cy, 120, 160)
        frame = bop.render_frame(
            _session_renderer,
            scene.replace(camera=camera),
            obj_ids=[5, 7, 9, 11],
            depth_scale=0.1,
            mm_per_unit=MM_PER_UNIT,
        )
        bop.write_bop_frame(root, im_id, frame)
        records[im_id] = frame
        records[im_id]["image"] = _session_renderer.render(scene.replace(camera=camera))
    bop.write_scene_json(root, {k: v for k, v in records.items()})
    return root, scene, records


def test_model_points_land_in_their_masks(written):
    root, scene, _ = written
    cameras = json.loads((root / "scene_camera.json").read_text())
    gts = json.loads((root / "scene_gt.json").read_text())
    assert sorted(cameras) == sorted(gts) == ["0", "1"]
    for im_id, gt_list in gts.items():
        K = np.array(cameras[im_id]["cam_K"]).reshape(3, 3)
        assert [g["obj_id"] for g in gt_list] == [5, 7, 9, 11]
        for gt_id, gt in enumerate(gt_list):
            obj = scene.objects[gt_id]
            R = np.array(gt["cam_R_m2c"]).reshape(3, 3)
            t = np.array(gt["cam_t_m2c"])
            X = obj.mesh.vertices * MM_PER_UNIT  # the model, in mm
            x = X @ R.T + t
            uv = x[:, :2] / x[:, 2:] @ K[:2, :2].T + K[:2, 2]
            name = f"{int(im_id):06d}_{gt_id:06d}.png"
            mask = np.array(PILImage.open(root / "mask" / name)) > 0
            rows, cols = np.rint(uv[:, 1]).astype(int), np.rint(uv[:, 0]).astype(int)
            inside = (rows >= 0) & (rows < mask.shape[0]) & (cols >= 0) & (cols < mask.shape[1])
            assert inside.mean() > 0.9
            # vertices on the silhouette lie on the mask's edge: inside it, or one pixel off
            assert dilate(mask)[rows[inside], cols[inside]].all()
            # the centroids of faces turned towards the camera lie well inside the
            # silhouette: every one lands on the mask (a half-pixel error would not)
            corners = x[obj.mesh.faces]
            normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
            centroid = corners.mean(axis=1)
            facing = (
                -(normal * centroid).sum(1)
                / np.linalg.norm(normal, axis=1)
                / np.linalg.norm(centroid, axis=1)
            )
            front = centroid[facing > 0.5]
            uv_c = front[:, :2] / front[:, 2:] @ K[:2, :2].T + K[:2, 2]
            r, c = np.rint(uv_c[:, 1]).astype(int), np.rint(uv_c[:, 0]).astype(int)
            ok = (r >= 0) & (r < mask.shape[0]) & (c >= 0) & (c < mask.shape[1])
            assert ok.sum() > 20
            assert mask[r[ok], c[ok]].all(), (im_id, gt_id)


def test_depth_times_depth_scale_is_the_rendered_depth(written):
    root, _, records = written
    cameras = json.loads((root / "scene_camera.json").read_text())
    for im_id, frame in records.items():
        depth = np.array(PILImage.open(root / "depth" / f"{im_id:06d}.png")).astype(np.float64)
        scale = cameras[str(im_id)]["depth_scale"]
        rendered = frame["image"].depth.astype(np.float64) * MM_PER_UNIT
        assert np.abs(depth * scale - rendered).max() <= scale / 2 + 1e-3
        assert np.array_equal(depth > 0, frame["image"].mask)


def test_gt_info_counts_and_boxes(written):
    root, _, _ = written
    infos = json.loads((root / "scene_gt_info.json").read_text())
    for im_id, info_list in infos.items():
        union = np.zeros((120, 160), dtype=bool)
        for gt_id, info in enumerate(info_list):
            name = f"{int(im_id):06d}_{gt_id:06d}.png"
            mask = np.array(PILImage.open(root / "mask" / name)) > 0
            visib = np.array(PILImage.open(root / "mask_visib" / name)) > 0
            assert not (visib & ~mask).any(), "the visible part lies inside the amodal mask"
            assert not (visib & union).any(), "visible masks do not overlap"
            union |= visib
            assert info["px_count_all"] == mask.sum()
            assert info["px_count_visib"] == visib.sum()
            assert info["visib_fract"] == pytest.approx(visib.sum() / mask.sum())
            x, y, w, h = info["bbox_visib"]
            rows, cols = np.nonzero(visib)
            assert (x, y, x + w - 1, y + h - 1) == (cols.min(), rows.min(), cols.max(), rows.max())
        rgb = np.array(PILImage.open(root / "rgb" / f"{int(im_id):06d}.png"))
        assert rgb.shape == (120, 160, 3)


def test_mask_files_read_back_as_the_frames_masks_in_0_and_255(written):
    """What BOP's readers get (bop_toolkit's inout.load_im is imageio's, Pillow's here):
    8-bit grey, 255 on the mask, 0 elsewhere, pixel for pixel the frame's masks,
    though only each mask's box was compressed."""
    root, _, records = written
    for im_id, frame in records.items():
        for folder in bop.MASK_FOLDERS:
            for gt_id, mask in enumerate(frame[folder]):
                png = PILImage.open(root / folder / f"{im_id:06d}_{gt_id:06d}.png")
                assert png.mode == "L"
                pixels = np.array(png)
                assert pixels.dtype == np.uint8 and pixels.shape == mask.shape
                assert np.array_equal(pixels, np.where(mask, 255, 0).astype(np.uint8))


@pytest.mark.parametrize(
    "box", [[3, 2, 4, 3], [-1, -1, -1, -1], [0, 0, 2, 2], [5, 4, 9, 9], [-2, 0, 8, 6]]
)
def test_a_mask_whose_box_misses_its_pixels_is_written_whole(box):
    """write_bop_frame encodes a mask's gt_info box only when the box holds every pixel
    of it (checked); a box that does not (an edited frame), or does not fit, gives way
    to the mask's own."""
    from .test_png import decode

    mask = np.zeros((6, 8), dtype=bool)
    mask[2:5, 3:7] = True
    mask[0, 7] = box != [3, 2, 4, 3]  # outside the first box only when the box is wrong
    png = bop._mask_png(mask, box)
    assert np.array_equal(decode(png), np.where(mask, 255, 0).astype(np.uint8))
    empty = bop._mask_png(np.zeros((6, 8), dtype=bool), box)
    assert np.array_equal(decode(empty), np.zeros((6, 8), np.uint8))


def test_rewriting_keeps_earlier_images(written, tmp_path):
    root, _, records = written
    before = json.loads((root / "scene_gt.json").read_text())
    bop.write_scene_json(root, {1: records[1]})
    assert json.loads((root / "scene_gt.json").read_text()) == before


def test_gt_info_counts_come_from_renders_of_each_object(_session_renderer):
    """The counts against truth from elsewhere, not from the masks the writer derived
    them from: px_count_all is a render of the object alone, px_count_visib its pixels
    in a render's object ids; an object alone in its frame is all visible (1.0)."""
    scene = posed_scene(4)
    frame = bop.render_frame(_session_renderer, scene, mm_per_unit=MM_PER_UNIT)
    ids = _session_renderer.render(scene, outputs=("object_id",)).object_id
    for k, info in enumerate(frame["gt_info"]):
        alone = _session_renderer.render(scene.replace(objects=[scene.objects[k]])).mask
        assert info["px_count_all"] == alone.sum() > 0
        assert info["px_count_visib"] == (ids == k).sum()
        assert info["visib_fract"] == pytest.approx((ids == k).sum() / alone.sum(), rel=1e-12)
    one = scene.replace(objects=[scene.objects[0]])
    (info,) = bop.render_frame(_session_renderer, one, mm_per_unit=MM_PER_UNIT)["gt_info"]
    assert info["px_count_visib"] == info["px_count_all"] > 0 and info["visib_fract"] == 1.0


def test_depth_out_of_range_is_refused(_session_renderer):
    with pytest.raises(ValueError, match="depth_scale: depth .* exceeds the 16-bit range"):
        bop.render_frame(_session_renderer, posed_scene(2), depth_scale=1e-3, mm_per_unit=1e4)


def test_depth_at_the_16_bit_limit_exactly_is_written(_session_renderer):
    """The farthest pixel at 65535 depth units exactly is written (as 65535); one unit
    past it, 65536, is refused."""
    scene = posed_scene(2)
    far = float(_session_renderer.render(scene).depth.astype(np.float64).max())
    frame = bop.render_frame(_session_renderer, scene, depth_scale=far / 65535)
    assert frame["depth"].max() == 65535
    with pytest.raises(ValueError, match="exceeds the 16-bit range"):
        bop.render_frame(_session_renderer, scene, depth_scale=far / 65536)


def test_the_camera_record_is_the_camera_rendered(written):
    root, scene, records = written
    cameras = json.loads((root / "scene_camera.json").read_text())
    gts = json.loads((root / "scene_gt.json").read_text())
    for im_id in cameras:
        rec = cameras[im_id]
        K = np.array(rec["cam_K"]).reshape(3, 3)
        R = np.array(rec["cam_R_w2c"]).reshape(3, 3)
        t = np.array(rec["cam_t_w2c"]) / MM_PER_UNIT
        camera = glshade.Camera.from_opencv(K, R, t, 120, 160)
        # re-rendering through the recorded camera gives the recorded image
        again = glshade.render(scene.replace(camera=camera))
        assert np.array_equal(again.mask, records[int(im_id)]["image"].mask)
        for gt, obj in zip(gts[im_id], scene.objects, strict=True):
            m2c = np.eye(4)
            m2c[:3, :3], m2c[:3, 3] = R, t
            m2c = m2c @ obj.pose
            assert np.allclose(np.array(gt["cam_R_m2c"]).reshape(3, 3), m2c[:3, :3], atol=1e-12)
            assert np.allclose(np.array(gt["cam_t_m2c"]) / MM_PER_UNIT, m2c[:3, 3], atol=1e-9)


def test_blended_or_scaled_frames_are_refused(_session_renderer):
    scene = posed_scene(2)
    with pytest.raises(ValueError, match="samples: a positive integer, got 0"):
        bop.render_frame(_session_renderer, scene, samples=0)
    with pytest.raises(ValueError, match="outputs: "):
        bop.render_frame(_session_renderer, scene, outputs=("normals",))
    obj = scene.objects[0]
    scaled = glshade.Object(obj.mesh, obj.pose @ np.diag([2.0, 2.0, 2.0, 1.0]), allow_scale=True)
    with pytest.raises(ValueError, match=r"objects\[0\]: BOP poses are rigid"):
        bop.render_frame(_session_renderer, scene.replace(objects=[scaled]))


def test_amodal_masks_are_each_object_rendered_alone_byte_for_byte(_session_renderer):
    """The amodal masks come from the frame's one render with object ids where nothing
    can hide an object, from the coverage pass elsewhere: byte for byte each object
    rendered alone (as every mask was made before), both ways taken, and no render of
    one object alone."""
    renderer = _session_renderer
    calls, passes = [], []
    own, own_pass = renderer.render, renderer.coverage_masks

    def counted(scene, *args, **kwargs):
        calls.append(len(scene.items))
        return own(scene, *args, **kwargs)

    def counted_pass(scene, indices, *args, **kwargs):
        passes.append(list(indices))
        return own_pass(scene, indices, *args, **kwargs)

    crowded = posed_scene(4)
    apart = []  # the same objects, two of them moved apart: nothing can hide those
    for k, obj in enumerate(crowded.items):
        pose = obj.pose.copy()
        pose[0, 3] += (0.0, 0.0, -8.0, 8.0)[k]
        apart.append(glshade.Object(obj.mesh, pose, obj.material))
    scene = make_scene(apart, size=(120, 320))
    for angle, distance in ((0.0, 1.0), (25.0, 1.0), (70.0, 0.6), (140.0, 1.6), (200.0, 3.0)):
        view = scene.replace(camera=_turned(scene.camera, angle, distance))
        renderer.render = counted  # type: ignore[method-assign]
        renderer.coverage_masks = counted_pass  # type: ignore[method-assign]
        try:
            frame = bop.render_frame(renderer, view, depth_scale=1.0, mm_per_unit=MM_PER_UNIT)
        finally:
            del renderer.render, renderer.coverage_masks
        _assert_masks_alone(renderer, view, frame)
    assert 1 not in calls  # no object rendered alone
    drawn = sum(len(p) for p in passes)
    assert 0 < drawn < 5 * 4  # some objects needed the pass, not all
    assert all(len(p) > 0 for p in passes)  # no pass for nothing


def _turned(c: glshade.Camera, angle: float, distance: float) -> glshade.Camera:
    """The camera turned about the vertical axis by ``angle`` degrees, ``distance`` times
    as far from the origin."""
    turn = np.radians(angle)
    R = np.array([[np.cos(turn), -np.sin(turn), 0], [np.sin(turn), np.cos(turn), 0], [0, 0, 1]])
    return glshade.Camera(
        R @ c.position * distance, c.rotation @ R.T, c.fx, c.fy, c.cx, c.cy, c.rows, c.cols
    )


def _assert_masks_alone(renderer, view, frame, **options):
    """Each amodal mask is the mask of a render of its object alone, byte for byte; each
    visible mask the frame's object ids."""
    for k, obj in enumerate(view.items):
        want = renderer.render(view.replace(objects=[obj]), **options).mask
        got = frame["mask"][k]
        assert got.dtype == want.dtype and got.tobytes() == want.tobytes(), k
        assert got.flags.c_contiguous and got.shape == want.shape, k
        assert np.array_equal(frame["mask_visib"][k], frame["object_id"] == k)


@pytest.mark.parametrize(
    "options",
    [{}, {"shading": "flat"}, {"visibility": "painter"}, {"cull": "back"}, {"max_error": 0.01}],
)
def test_overlapping_objects_masks_from_the_pass_are_renders_alone(_session_renderer, options):
    """Objects through and behind each other (every one another may hide), the camera
    also inside the scene (near planes that clip some objects) and close (objects partly
    outside the image): the coverage pass gives every amodal mask a render alone gives."""
    renderer = _session_renderer
    hidden, clipped = 0, 0
    for inside in (False, True):
        scene = posed_scene(5, inside=inside)
        for angle, distance in ((0.0, 1.0), (70.0, 0.6), (200.0, 0.35)):
            view = scene.replace(camera=_turned(scene.camera, angle, distance))
            frame = bop.render_frame(renderer, view, mm_per_unit=MM_PER_UNIT, **options)
            _assert_masks_alone(renderer, view, frame, **options)
            for k, mask in enumerate(frame["mask"]):
                hidden += int(mask.sum() > frame["mask_visib"][k].sum())
                border = mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any()
                clipped += int(border)
    assert hidden > 0 and clipped > 0  # the cases this test is for did occur


def test_more_objects_than_one_pass_holds(_session_renderer):
    """More objects than one pass's bits (glshade.gl.coverage.BITS): each group of them
    its own pass, every mask still a render alone."""
    from glshade.gl.coverage import BITS

    renderer = _session_renderer
    objects = posed_objects(5)
    crowd = []
    for k in range(BITS + 6):  # each shape again, shifted along a row, overlapping
        obj = objects[k % len(objects)]
        pose = obj.pose.copy()
        pose[:3, 3] += [0.35 * (k - BITS / 2), 0.1 * (k % 3), 0.0]
        crowd.append(glshade.Object(obj.mesh, pose, obj.material))
    scene = make_scene(crowd, size=(96, 200))
    indices = list(range(len(crowd)))[::-1]  # any order
    masks = renderer.coverage_masks(scene, indices)
    assert len(masks) == len(crowd) > BITS
    for k, mask in zip(indices, masks, strict=True):
        want = renderer.render(scene.replace(objects=[crowd[k]])).mask
        assert mask.tobytes() == want.tobytes() and want.any(), k
    with pytest.raises(ValueError, match="indices"):
        renderer.coverage_masks(scene, [len(crowd)])


def test_without_a_coverage_pass_objects_are_rendered_alone(_session_renderer):
    """A back end with no coverage pass (only ``render``): the amodal masks come from
    renders alone, the same bytes; and the seed preset has no pass (its own scanline
    program)."""
    renderer = _session_renderer

    class RenderOnly:
        def __init__(self):
            self.alone = 0

        def render(self, scene, *args, **kwargs):
            self.alone += len(scene.items) == 1
            return renderer.render(scene, *args, **kwargs)

    view = posed_scene(4).replace(camera=_turned(posed_scene(4).camera, 25.0, 1.0))
    plain = RenderOnly()
    frame = bop.render_frame(plain, view, mm_per_unit=MM_PER_UNIT)
    assert plain.alone > 0
    _assert_masks_alone(renderer, view, frame)
    assert renderer.coverage_masks(view, [0], preset="seed") is None


def test_the_cpu_reference_gives_its_renders_alone_masks_without_them():
    """On the CPU reference the amodal masks come from its rasteriser's fragments of
    each object (``ReferenceRenderer.coverage_masks``), not a shaded render each: byte
    for byte its renders alone, overlapping objects and the camera inside the scene."""
    from glshade.reference.render import ReferenceRenderer

    reference = ReferenceRenderer()
    alone = []
    own = reference.render

    def counted(scene, *args, **kwargs):
        alone.append(len(scene.items) == 1)
        return own(scene, *args, **kwargs)

    for inside in (False, True):
        scene = posed_scene(4, inside=inside)
        view = scene.replace(camera=_turned(scene.camera, 70.0, 0.6))
        reference.render = counted  # type: ignore[method-assign]
        try:
            frame = bop.render_frame(reference, view, mm_per_unit=MM_PER_UNIT)
        finally:
            del reference.render
        assert not any(alone)
        _assert_masks_alone(reference, view, frame)
        assert any(
            m.sum() > v.sum() for m, v in zip(frame["mask"], frame["mask_visib"], strict=True)
        )
    with pytest.raises(ValueError, match="indices"):
        reference.coverage_masks(view, [-1])
    assert reference.coverage_masks(view, [0], preset="seed") is None


def test_an_object_cut_by_its_own_near_plane_keeps_its_own_cut(_session_renderer):
    """A floor just below the camera reaching behind it, and a far object that makes the
    scene's far plane (so its near plane, far * 1e-5) 20 times the floor's own: the
    floor's near plane cuts it inside the image, at a row that depends on which near
    plane it is. Its amodal mask is its render alone's (its own planes), not cut where
    the scene's planes would cut it, on the GPU and on the CPU reference."""
    renderer = _session_renderer
    floor = glshade.Mesh(
        np.array([[-5.0, -5.0, 0.0], [5.0, -5.0, 0.0], [5.0, 5.0, 0.0], [-5.0, 5.0, 0.0]]),
        np.array([[0, 1, 2], [0, 2, 3]]),
    )
    far_ball = posed_objects(2)[1]
    pose = far_ball.pose.copy()
    pose[:3, 3] = [0.0, 300.0, 0.0]
    objects = [glshade.Object(floor, np.eye(4)), glshade.Object(far_ball.mesh, pose)]
    camera = glshade.Camera.look_at(
        [0.0, 0.0, 1e-3], [0.0, 1.0, 1e-3], [0, 0, 1], 1.0, 1.2, 1.6, 96, 128
    )
    scene = make_scene(objects, size=(96, 128)).replace(camera=camera)
    from glshade.reference.render import ReferenceRenderer

    for each in (renderer, ReferenceRenderer()):  # the GL pass, the reference's fragments
        frame = bop.render_frame(each, scene, mm_per_unit=MM_PER_UNIT, depth_scale=10.0)
        _assert_masks_alone(each, scene, frame)
        in_scene = each.render(scene).mask  # the floor cut at the scene's near plane
        assert frame["mask"][0][-1].all() and not in_scene[-1].any()
