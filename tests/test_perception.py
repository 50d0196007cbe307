"""The geometric pose estimator recovers known object poses from ground-truth masks."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.geometry import quat_tilt, quat_yaw
from fetch_tidy.perception.camera import Camera
from fetch_tidy.perception.geometric import Blob, GeometricEstimator, model_shapes, with_counts
from fetch_tidy.perception.reader import TableReader
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT, object_info


@pytest.fixture(scope="module")
def env():
    e = FetchTidyEnv(object_set="proxy", control="joint", arm_start="tucked")
    yield e
    e.close()


def _errors(env, seed, tidy):
    env.reset(seed=seed)
    if tidy:
        env.arrange(env.goal_poses)
    w, h = 128, 96
    cam_id = env.scene.camera_ids["top"]
    cam = Camera.of(env.model, env.data, cam_id, w, h)
    mask = env.render_images("top", w, h, ("segmentation",))["segmentation"][0]
    found = GeometricEstimator(cam, env.config.table.height, shapes=model_shapes(env.scene)).estimate(mask)
    truth = env.object_poses()
    pos, yaw = [], []
    for name in set(env.object_names):
        idx = [i for i, n in enumerate(env.object_names) if n == name]
        est = [e for e in found if e.name == name]
        assert len(est) == len(idx), name
        cost = np.array([[np.linalg.norm(e.pose[:2] - truth[i, :2]) for i in idx] for e in est])
        rows, cols = linear_sum_assignment(cost)
        pos += cost[rows, cols].tolist()
        if not object_info(name).symmetric:
            yaw += [
                abs(math.remainder(est[r].pose[2] - quat_yaw(truth[idx[c], 3:]), math.pi))
                for r, c in zip(rows, cols, strict=True)
            ]
    return pos, yaw


def test_a_camera_at_another_size_is_the_camera_rendered_at_that_size(env):
    """``Camera.at_size`` gives the calibration MuJoCo's renderer has at that size: the same world
    point lands on the same place of the picture (pixel centres scaled)."""
    cam_id = env.scene.camera_ids["top"]
    small = Camera.of(env.model, env.data, cam_id, 128, 96)
    big = Camera.of(env.model, env.data, cam_id, 256, 192)
    np.testing.assert_allclose(small.at_size(256, 192).K, big.K)
    assert small.at_size(256, 192).size == (256, 192)
    point = np.array([[0.7, 0.1, 0.45]])
    np.testing.assert_allclose((small.project(point) + 0.5) * 2, big.project(point) + 0.5)


@pytest.mark.parametrize("tidy", [False, True], ids=["messy", "tidy"])
def test_geometric_estimator_recovers_poses_from_true_masks(env, tidy):
    pos, yaw = [], []
    for seed in range(4):
        p, y = _errors(env, seed, tidy)
        pos += p
        yaw += y
    assert np.median(pos) < 0.01 and max(pos) < 0.03
    assert np.degrees(np.median(yaw)) < 8


def test_known_counts_split_and_drop_blobs():
    a = np.zeros((10, 20), bool)
    a[2:8, 1:9] = True  # 48 px
    b = np.zeros((10, 20), bool)
    b[2:5, 12:15] = True  # 9 px
    blobs = [Blob("005_tomato_soup_can", a, 1, 1, 30.0), Blob("005_tomato_soup_can", b, 1, 1, 30.0)]
    more = with_counts(blobs, {"005_tomato_soup_can": 3})
    assert [x.objects for x in more] == [2, 1]  # the big blob (1.6 objects' area) is split
    most = with_counts(blobs, {"005_tomato_soup_can": 4})
    assert sum(x.objects for x in most) == 3  # no blob is big enough for a 4th: the class stays short
    fewer = with_counts(blobs, {"005_tomato_soup_can": 1})
    assert len(fewer) == 1 and fewer[0].pixels is a  # the smaller one is dropped
    assert with_counts(blobs, {}) == blobs
    missing = with_counts(blobs, {"003_cracker_box": 2})
    assert all(x.name != "003_cracker_box" for x in missing)  # nothing to split: none invented here


def test_mask_of_the_wrong_size_is_refused(env):
    cam = Camera.of(env.model, env.data, env.scene.camera_ids["top"], 128, 96)
    with pytest.raises(ValueError, match="need"):
        GeometricEstimator(cam, env.config.table.height).estimate(np.zeros((48, 64), np.uint8))


def test_dope_decoding_recovers_poses_from_perfect_maps(env):
    """Belief maps and fields rendered from the true key points, decoded and solved by EPnP."""
    import torch

    from fetch_tidy.perception.keypoint_estimator import KeypointEstimator, project_keypoints, render_targets

    env.reset(seed=1)
    w, h = 128, 96
    cam = Camera.of(env.model, env.data, env.scene.camera_ids["top"], w, h)
    truth = env.object_poses()
    maps = render_targets(
        [project_keypoints(n, p, cam.K, cam.T) for n, p in zip(env.object_names, truth, strict=True)], (w, h)
    )
    mask = env.render_images("top", w, h, ("segmentation",))["segmentation"][0].astype(np.uint8)
    est = KeypointEstimator(lambda x: torch.from_numpy(maps)[None], lambda rgb: mask, cam, env.config.table.height)
    found = est.estimate(np.zeros((h, w, 3), np.uint8))
    assert len(found) >= len(truth) - 1  # two centroids closer than a pixel or two may merge
    errors = []
    for e in found:
        idx = [i for i, n in enumerate(env.object_names) if n == e.name]
        errors.append(min(np.linalg.norm(e.pose[:2] - truth[i, :2]) for i in idx))
    assert np.median(errors) < 0.01


def test_the_shipped_dope_style_network_recovers_tidy_poses(ycb_dir):
    """On real-mesh tidy renders it finds at least 70 % of the objects within 3 cm (table-plane EPnP)."""
    import torch

    from fetch_tidy.imagine.translating import TranslatingImaginer
    from fetch_tidy.imagine.weights import SHIPPED, load_weights
    from fetch_tidy.perception.keypoint_estimator import KeypointEstimator

    net, _ = load_weights(SHIPPED / "keypoints.pt", "keypoints", torch.device("cpu"))
    seg = TranslatingImaginer("pix2pix")
    env = FetchTidyEnv(object_set="ycb", ycb_dir=str(ycb_dir), control="joint", arm_start="tucked")
    errors, total = [], 0
    try:
        for seed in range(40000, 40004):
            env.reset(seed=seed)
            env.arrange(env.goal_poses)
            cam = Camera.of(env.model, env.data, env.scene.camera_ids["top"], 128, 96)
            rgb = env.render_images("top", 128, 96, ("rgb",))["rgb"]
            found = KeypointEstimator(net, seg.segment_rgb, cam, env.config.table.height).estimate(rgb)
            truth = env.object_poses()
            total += len(truth)
            for name in set(env.object_names):
                idx = [i for i, n in enumerate(env.object_names) if n == name]
                est = [e for e in found if e.name == name]
                if est:
                    cost = np.array([[np.linalg.norm(e.pose[:2] - truth[i, :2]) for i in idx] for e in est])
                    r, c = linear_sum_assignment(cost)
                    errors += cost[r, c].tolist()
    finally:
        env.close()
    near = [e for e in errors if e < 0.03]
    assert len(near) >= 0.7 * total and np.median(near) < 0.015


def _depth_reading(env, mask, areas):
    """A reader of the top camera (128x96 RGB, 512x384 depth) that segments any image as
    ``mask``, and the depth image it reads the table with."""
    cam_id = env.scene.camera_ids["top"]
    cam, depth_cam = (Camera.of(env.model, env.data, cam_id, w, h) for w, h in ((128, 96), (512, 384)))
    reader = TableReader(lambda rgb: mask, cam, env.config.table, areas, model_shapes(env.scene), depth_cam)
    return reader, env.render_images("top", 512, 384, ("depth",))["depth"]


def test_a_class_the_image_does_not_count_is_not_read_from_a_few_mislabelled_pixels(env):
    """Four pixels at a potted meat can's edge labelled gelatin box, too few for the image to count
    one: the reading with depth finds the objects on the table, and no gelatin box (its top-down map
    takes its labels from the same mask, and a few cells of a class are no object)."""
    names = ["010_potted_meat_can", "008_pudding_box", "003_cracker_box"]
    env.reset(seed=1, options={"objects": names})
    images = env.render_images("top", 128, 96, ("rgb", "segmentation"))
    mask = images["segmentation"][0].copy()
    can, gelatin = (SEG_FIRST_OBJECT + OBJECT_NAMES.index(n) for n in ("010_potted_meat_can", "009_gelatin_box"))
    ys, xs = np.nonzero(mask == can)
    edge = np.argsort(-ys)[:4]  # the can's lowest pixels in the image: its side, near the table
    mask[ys[edge], xs[edge]] = gelatin
    areas = {
        SEG_FIRST_OBJECT + OBJECT_NAMES.index(n): float((mask == SEG_FIRST_OBJECT + OBJECT_NAMES.index(n)).sum())
        for n in names
    }
    areas[gelatin] = areas[can]
    reader, depth = _depth_reading(env, mask, areas)
    assert "009_gelatin_box" not in {k for k, v in reader.counts(mask).items() if v}
    _, found = reader.read(images["rgb"], depth)
    assert sorted(e.name for e in found) == sorted(names), [(e.name, round(e.iou, 2)) for e in found]


@pytest.mark.parametrize("turn", ["face", "side"])
def test_a_box_lying_down_is_read_as_one_lying_object_not_as_standing_ones(env, turn):
    """A cracker box tipped onto its face (6 cm high) or its side (16 cm) beside one standing:
    its footprint could hold two or three standing boxes, and a standing one fits it well enough
    to be grasped at (fingers closing on air 15 cm above it). Read with depth, it is one object
    lying down, and the standing box, the pudding box and the counts are read as they are."""
    names = ["003_cracker_box", "003_cracker_box", "008_pudding_box"]
    env.reset(seed=1, options={"objects": names})
    env.arrange([(0.50, 0.30, 0.0), (0.55, -0.02, 0.0), (0.72, -0.25, 0.5)])
    slot, d = env.scene.slot_qpos[0], env.data
    # Turned a quarter about the footprint's short axis (onto a side) or its long one (a face),
    # set down just above the table (its origin is at the middle of its bottom).
    axis = (1.0, 0.0, 0.0) if turn == "side" else (0.0, 1.0, 0.0)
    rest = max(object_info(names[0]).half_extents) if turn == "side" else min(object_info(names[0]).half_extents)
    d.qpos[slot : slot + 3] = (0.50, 0.30, env.config.table.height + rest + 0.002)
    d.qpos[slot + 3 : slot + 7] = (math.cos(math.pi / 4), *(math.sin(math.pi / 4) * np.array(axis)))
    d.qvel[:] = 0.0
    mujoco.mj_forward(env.model, d)
    mujoco.mj_step(env.model, d, 600)
    truth = env.object_poses()
    assert math.degrees(quat_tilt(truth[0, 3:])) == pytest.approx(90, abs=3)
    images = env.render_images("top", 128, 96, ("rgb", "segmentation"))
    areas = {SEG_FIRST_OBJECT + OBJECT_NAMES.index(n): 600.0 for n in names}
    reader, depth = _depth_reading(env, images["segmentation"][0], areas)
    _, found = reader.read(images["rgb"], depth, {"003_cracker_box": 2, "008_pudding_box": 1})
    described = [(e.name, np.round(e.pose, 3).tolist(), round(e.iou, 2), e.standing) for e in found]
    lying = [e for e in found if not e.standing]
    assert len(found) == 3 and len(lying) == 1, described
    body = env.model.jnt_bodyid[list(env.model.jnt_qposadr).index(slot)]
    middle = env.data.xipos[body][:2]  # its centre of mass: the middle of a uniform box
    assert lying[0].name == "003_cracker_box" and np.linalg.norm(lying[0].pose[:2] - middle) < 0.06, described
    for e, i in ((e, i) for e in found if e.standing for i in (1, 2) if e.name == names[i]):
        assert np.linalg.norm(e.pose[:2] - truth[i, :2]) < 0.01, described
