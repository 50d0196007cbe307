"""Objects lying down, read from the top-down map's heights: one object per region, only where
the standing objects fall short of the counts, and only at a height the class lies at."""

from __future__ import annotations

import numpy as np
import pytest

from fetch_tidy.perception.depth import TableGrid, TopView
from fetch_tidy.perception.geometric import GeometricEstimator
from fetch_tidy.perception.lying import lying_heights, lying_level, lying_objects
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT, object_info
from fetch_tidy.scene.table import Table

SOUP, PUDDING, CRACKER = "005_tomato_soup_can", "008_pudding_box", "003_cracker_box"


def _id(name: str) -> int:
    return SEG_FIRST_OBJECT + OBJECT_NAMES.index(name)


class _Table:
    """A top-down map of a table with a standing soup can and a pudding box, to paint on."""

    def __init__(self) -> None:
        table = Table()
        grid = TableGrid.over(table, 0.004)
        w, h = grid.size
        self.x, self.y = np.meshgrid(
            grid.x0 + (np.arange(w) + 0.5) * grid.res, grid.y0 + (np.arange(h) + 0.5) * grid.res
        )
        self.classes = np.zeros((h, w), np.uint8)
        self.heights = np.full((h, w), np.nan, np.float32)
        self.top = GeometricEstimator(grid, table.height)
        self.paint(np.hypot(self.x - 0.60, self.y) < 0.034, SOUP, 0.101)
        self.pudding = (np.abs(self.x - 0.60) < 0.045) & (np.abs(self.y - 0.30) < 0.056)
        self.paint(self.pudding, PUDDING, 0.037)

    def paint(self, cells: np.ndarray, name: str, top: float) -> None:
        self.classes[cells] = _id(name)
        self.heights[cells] = top

    def view(self) -> TopView:
        return TopView(self.classes.copy(), np.zeros(self.classes.shape, bool), self.heights.copy())


def test_the_heights_a_class_lies_at():
    assert lying_heights(CRACKER) == pytest.approx((0.072, 0.164))  # on a face, on a side
    assert lying_heights(PUDDING) == () and lying_level(PUDDING) == 0.0  # lies taller than it stands
    assert lying_heights(CRACKER)[-1] < lying_level(CRACKER) < object_info(CRACKER).height


def test_a_region_at_a_height_its_class_lies_at_is_one_lying_object_where_the_counts_need_it():
    v = _Table()
    lying_can = (np.abs(v.x - 0.45) < 0.05) & (np.abs(v.y + 0.25) < 0.034)  # a soup can on its side
    v.paint(lying_can, SOUP, 0.068)
    kept, lying = lying_objects(v.view(), {SOUP: 2, PUDDING: 1}, v.top)
    assert [(e.name, e.standing, e.iou) for e in lying] == [(SOUP, False, 0.0)]
    assert lying[0].pose[:2] == pytest.approx([0.45, -0.25], abs=0.005)
    assert not (kept[lying_can] == _id(SOUP)).any() and (kept == _id(SOUP)).sum() > 100  # the standing can stays
    # The standing can and the pudding box already make the counts: not read as an object, yet
    # not left in the map to be fitted as a standing can either.
    kept, lying = lying_objects(v.view(), {SOUP: 1, PUDDING: 1}, v.top)
    assert not lying and not (kept[lying_can] == _id(SOUP)).any()


def test_a_region_mislabelled_on_a_shorter_object_stays_as_it_was():
    """Half the pudding box's top labelled soup can: 3.7 cm high, no height a soup can lies at."""
    v = _Table()
    half = v.pudding & (v.y > 0.30)
    v.paint(half, SOUP, 0.037)
    before = v.view()
    kept, lying = lying_objects(before, {SOUP: 2, PUDDING: 1}, v.top)
    assert not lying and np.array_equal(kept, before.classes)
