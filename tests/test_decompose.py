"""Concave objects collide as a few boxes that hug them, so that a grasp fits where the convex hull would not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fetch_tidy.motion.grasps import MAX_GRASP_WIDTH, top_down_grasps
from fetch_tidy.scene.decompose import box_decomposition
from fetch_tidy.scene.object_sets import load_library


def _box_mesh(lo, hi, start=0):
    """Vertices and triangles of an axis-aligned box."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    v = np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = [(a, b, c) for a, b, c, d in quads] + [(a, c, d) for a, b, c, d in quads]
    return v, np.array(f) + start


def _l_shape():
    """An L lying flat: a bar along x (18 x 4 cm) and a handle along y (5 x 12 cm), 5 cm thick."""
    v1, f1 = _box_mesh([-0.09, 0.04, 0.0], [0.09, 0.08, 0.05])
    v2, f2 = _box_mesh([0.0, -0.08, 0.0], [0.05, 0.04, 0.05], start=8)
    return np.vstack([v1, v2]), np.vstack([f1, f2])


def test_an_l_shape_becomes_boxes_that_enclose_it_and_leave_its_corner_empty():
    verts, faces = _l_shape()
    boxes = box_decomposition(verts, faces, max_boxes=4)
    assert 2 <= len(boxes) <= 4
    lo = np.array([c - h for c, h in boxes])
    hi = np.array([c + h for c, h in boxes])
    # Every vertex lies in some box (to a voxel).
    for p in verts:
        assert np.any(np.all((lo - 0.0041 <= p) & (p <= hi + 0.0041), axis=1)), p
    # The empty corner of the L, which its hull fills, is in none.
    for corner in ([-0.06, -0.05, 0.025], [0.08, -0.05, 0.025]):
        assert not np.any(np.all((lo <= corner) & (corner <= hi), axis=1))
    volume = sum(np.prod(2 * h) for _, h in boxes)
    solid = 0.18 * 0.04 * 0.05 + 0.05 * 0.12 * 0.05
    assert solid <= volume < 1.3 * solid


def test_bad_box_count_is_rejected():
    verts, faces = _l_shape()
    with pytest.raises(ValueError, match="1 or more"):
        box_decomposition(verts, faces, max_boxes=0)


def test_the_ycb_drill_collides_as_boxes_with_a_handle_the_fingers_fit(ycb_dir, cache_dir):
    model = load_library("ycb", ("035_power_drill",), ycb_dir, cache_dir).models["035_power_drill"]
    assert len(model.collision) > 1 and all(p.type == "box" for p in model.collision)
    spot = model.info.grasp_spot
    assert spot is not None and spot.width <= MAX_GRASP_WIDTH
    # The boxes under the handle's grasp spot lie within the width the spot gives the fingers.
    under = [p for p in model.collision if abs(p.pos[1] - spot.y) <= p.size[1] and abs(p.pos[0] - spot.x) <= p.size[0]]
    assert under
    for p in under:
        assert p.pos[0] - p.size[0] >= spot.x - spot.width / 2 - 1e-6
        assert p.pos[0] + p.size[0] <= spot.x + spot.width / 2 + 1e-6


def test_drill_grasps_close_across_its_handle_wherever_it_stands():
    yaw = math.radians(30.0)
    at = np.array([0.6, 0.1, 0.8])
    grasps = top_down_grasps("035_power_drill", yaw)
    assert grasps
    for g in grasps:
        site = g.grip_site(at, g.hand_yaw)
        c, s = math.cos(yaw), math.sin(yaw)
        handle = at[:2] + [c * g.point[0] - s * g.point[1], s * g.point[0] + c * g.point[1]]
        np.testing.assert_allclose(site[:2], handle, atol=1e-12)
        # Placed with any hand yaw, the footprint centre is where the held offset puts it.
        for hand in (0.3, -2.0):
            site = g.grip_site(at, hand)
            ch, sh = math.cos(hand), math.sin(hand)
            o = g.held_offset
            np.testing.assert_allclose(site[:2] + [ch * o[0] - sh * o[1], sh * o[0] + ch * o[1]], at[:2], atol=1e-12)
