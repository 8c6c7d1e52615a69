"""OccupancyGrid construction, conventions and input validation."""

from __future__ import annotations

import numpy as np
import pytest

import hevc_otpa as ho
from hevc_otpa.maps import load_scen, street_map


def test_shape_bounds_and_conversions():
    occ = np.zeros((4, 3), dtype=bool)
    occ[1, 2] = True
    g = ho.OccupancyGrid(occ, resolution=0.5, origin=(-1.0, 2.0))
    assert g.shape == (4, 3) and g.ndim == 2
    lo, hi = g.bounds
    np.testing.assert_allclose(lo, [-1.0, 2.0])
    np.testing.assert_allclose(hi, [1.0, 3.5])
    # cell (1, 2) covers [-0.5, 0] x [3, 3.5]; its centre
    np.testing.assert_allclose(g.cell_to_world([[1, 2]]), [[-0.25, 3.25]])
    np.testing.assert_array_equal(g.world_to_cell([[-0.25, 3.25], [-1.0, 2.0]]), [[1, 2], [0, 0]])
    # the centre of the occupied cell is inside O; a point 0.3 m to its left is 0.05 m away
    d = g.clearance([[-0.25, 3.25], [-0.8, 3.25]])
    np.testing.assert_allclose(d, [0.0, min(0.3, 0.2)])  # 0.2 m to the left border of the grid


def test_owns_its_occupancy_and_is_read_only():
    # issue 12, item 4: the grid kept a view of the caller's array while the
    # core kept a copy; mutating the array made the two disagree.
    occ = np.zeros((5, 5), dtype=bool)
    g = ho.OccupancyGrid(occ)
    assert not np.shares_memory(g.occupied, occ)
    with pytest.raises(ValueError):
        g.occupied[0, 0] = True
    occ[2, :] = True  # a wall the grid must not see
    assert not g.occupied.any()
    assert g.line_of_sight([0.5, 0.5], [4.5, 4.5])
    assert g.clearance([[2.5, 2.5]])[0] == pytest.approx(2.5)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.zeros((3, 3), dtype=np.uint8),), "bool array, got dtype uint8"),
        ((np.zeros(5, dtype=bool),), "2D or 3D, got 1D"),
        ((np.zeros((2, 2, 2, 2), dtype=bool),), "2D or 3D, got 4D"),
        ((np.zeros((0, 3), dtype=bool),), "empty"),
        ((np.zeros((3, 3), dtype=bool), -1.0), "resolution must be finite and > 0, got -1.0"),
        ((np.zeros((3, 3), dtype=bool), float("nan")), "resolution must be finite"),
        ((np.zeros((3, 3), dtype=bool), 1.0, (0.0,)), "origin must have 2 coordinates"),
        ((np.zeros((3, 3), dtype=bool), 1.0, (0.0, np.inf)), "origin must be finite"),
    ],
)
def test_rejects_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        ho.OccupancyGrid(*args)


def test_oversized_grid_is_rejected_before_allocation():
    # 2^29 cells: a broadcast view costs no memory; the core refuses it by size
    big = np.broadcast_to(np.zeros(1, dtype=bool), (1 << 15, 1 << 14))
    with pytest.raises(ValueError, match="exceeds the limit"):
        ho.OccupancyGrid(np.lib.stride_tricks.as_strided(big, big.shape, (0, 0)))


def test_movingai_orientation():
    m, s = street_map("Berlin_0_256")
    g = ho.OccupancyGrid.from_movingai(m)
    lines = m.read_text().splitlines()[4:]
    # MovingAI (x, y) = column x of row y  ->  occupied[x, y]
    for x, y in [(0, 0), (86, 0), (100, 37), (255, 255), (17, 200)]:
        assert g.occupied[x, y] == (lines[y][x] in "@OTW")
    # every scenario's start and goal are free cells
    for q in load_scen(s)[:200]:
        assert not g.occupied[q.start] and not g.occupied[q.goal]


def test_from_image_ros_convention(tmp_path):
    from matplotlib.image import imsave

    img = np.ones((3, 4))  # 3 rows, 4 columns, white = free
    img[0, 3] = 0.0  # top-right pixel dark
    p = tmp_path / "map.png"
    imsave(p, img, cmap="gray", vmin=0, vmax=1)
    g = ho.OccupancyGrid.from_image(p, resolution=0.1)
    assert g.shape == (4, 3)
    # top row of the image is the largest y; column 3 is x = 3
    assert g.occupied[3, 2] and g.occupied.sum() == 1
    g2 = ho.OccupancyGrid.from_image(p, resolution=0.1, negate=True)
    assert g2.occupied.sum() == 11


def test_npz_round_trip(tmp_path):
    occ = ho.maps.random_map("dense", (20, 30), seed=3)
    g = ho.OccupancyGrid(occ, 0.2, (1.0, -2.0))
    g.save_npz(tmp_path / "g.npz")
    h = ho.OccupancyGrid.load_npz(tmp_path / "g.npz")
    np.testing.assert_array_equal(h.occupied, g.occupied)
    assert h.resolution == g.resolution and h.origin == g.origin
