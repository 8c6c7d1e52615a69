"""ho.edt against scipy.ndimage.distance_transform_edt (independent reference)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.ndimage import distance_transform_edt

import hevc_otpa as ho


@st.composite
def occupancy(draw, ndim):
    shape = tuple(draw(st.integers(1, 40 if ndim == 2 else 14)) for _ in range(ndim))
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    occ = rng.random(shape) < draw(st.sampled_from([0.01, 0.1, 0.5, 0.9]))
    occ.flat[draw(st.integers(0, occ.size - 1))] = True  # at least one obstacle
    sampling = tuple(draw(st.sampled_from([1.0, 0.05, 0.3, 2.5])) for _ in range(ndim))
    return occ, sampling


@pytest.mark.parametrize("ndim", [1, 2, 3])
def test_matches_scipy(ndim):
    @settings(max_examples=120)
    @given(occupancy(ndim))
    def check(case):
        occ, sampling = case
        ours = ho.edt(occ, sampling)
        ref = distance_transform_edt(~occ, sampling=sampling)
        assert ours.dtype == np.float64 and ours.shape == occ.shape
        np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)

    check()


def test_street_map_exact():
    occ = ho.OccupancyGrid.from_movingai(ho.maps.street_map("Boston_0_256")[0]).occupied
    np.testing.assert_allclose(
        ho.edt(occ, 0.5), distance_transform_edt(~occ, sampling=0.5), atol=1e-9
    )


def test_no_obstacle_is_infinite():
    assert np.all(np.isinf(ho.edt(np.zeros((3, 4), bool))))


@pytest.mark.parametrize(
    ("occ", "sampling", "match"),
    [
        (np.zeros((3, 3), np.uint8), 1.0, "bool array"),
        (np.zeros((3, 3), bool), -0.5, r"sampling\[0\] must be finite and > 0, got -0.5"),
        (np.zeros((3, 3), bool), (1.0, np.nan), r"sampling\[1\] must be finite"),
        (np.zeros((3, 3), bool), (1.0, 1.0, 1.0), "sampling"),
        (np.zeros((0, 3), bool), 1.0, "shape"),
        (np.zeros((2, 2, 2, 2), bool), 1.0, "ndim|dimension"),
    ],
)
def test_errors(occ, sampling, match):
    with pytest.raises(ValueError, match=match):
        ho.edt(occ, sampling)


def test_non_contiguous_input_is_handled():
    occ = np.random.default_rng(0).random((30, 20)) < 0.2
    view = occ.T  # Fortran order
    np.testing.assert_allclose(ho.edt(view), distance_transform_edt(~view), atol=1e-9)
