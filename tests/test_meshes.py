"""Decimated visual meshes keep their shape and their texture coordinates."""

from __future__ import annotations

import numpy as np

from fetch_tidy.scene.meshes import decimate, decimated_mesh, load_mesh_arrays, mesh_bounds


def test_decimated_ycb_mesh_keeps_bounds_and_uvs(full_ycb_dir, cache_dir):
    src = full_ycb_dir / "meshes" / "003_cracker_box.msh"
    v, uv, f = load_mesh_arrays(src)
    out = decimated_mesh(src, 2000, cache_dir)
    v2, uv2, f2 = load_mesh_arrays(out)
    assert len(f2) <= 2000 < len(f)
    np.testing.assert_allclose(v2.min(0), v.min(0), atol=2e-3)
    np.testing.assert_allclose(v2.max(0), v.max(0), atol=2e-3)
    # Every kept vertex is an original vertex with that vertex's texture coordinate.
    for i in range(0, len(v2), 37):
        d = np.linalg.norm(v - v2[i], axis=1)
        same = d < 1e-6
        assert same.any()
        assert np.min(np.linalg.norm(uv[same] - uv2[i], axis=1)) < 1e-6
    assert decimated_mesh(src, 2000, cache_dir) == out  # cached


def test_small_mesh_is_left_alone():
    v = np.random.default_rng(0).normal(size=(4, 3))
    f = np.array([[0, 1, 2], [0, 2, 3]])
    v2, uv2, f2 = decimate(v, None, f, 100)
    assert v2 is v and f2 is f and uv2 is None


def test_bounds_of_an_obj_mesh(tmp_path, official_ycb, cache_dir):
    root = official_ycb(tmp_path / "ycb", size=0.03, height=0.1)
    lo, hi = mesh_bounds(root / "005_tomato_soup_can" / "google_16k" / "textured.obj", cache_dir)
    np.testing.assert_allclose(lo, [-0.02, -0.05, 0.005], atol=1e-6)
    np.testing.assert_allclose(hi, [0.04, 0.01, 0.105], atol=1e-6)
