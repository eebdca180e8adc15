"""Tests of auvblocks.linear.describing: the describing function of the saturation."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from auvblocks import linear as lin
from auvblocks.exceptions import ParameterError


def test_describing_function_of_saturation():
    n = lin.saturation_describing_function(50.0, [10.0, 50.0, 100.0, 1e4])
    assert n[0] == pytest.approx(1.0) and n[1] == pytest.approx(1.0)
    assert 0 < n[3] < n[2] < 1


def test_describing_function_closed_form():
    a = np.array([0.0, 0.5, 2.0, 10.0])
    r = np.minimum(1.0, 1.0 / np.maximum(a, 1e-300))
    want = np.where(a <= 1.0, 1.0, (2 / np.pi) * (np.arcsin(r) + r * np.sqrt(1 - r**2)))
    np.testing.assert_allclose(lin.saturation_describing_function(1.0, a), want, rtol=1e-12)
    np.testing.assert_allclose(
        lin.saturation_describing_function(1.0, a),
        np.real(ct.describing_function(ct.saturation_nonlinearity(1.0), a)),
    )


def test_describing_function_keeps_the_shape():
    assert lin.saturation_describing_function(1.0, 2.0).shape == ()
    assert lin.saturation_describing_function(1.0, np.ones((2, 3))).shape == (2, 3)
    assert lin.saturation_describing_function(1.0, []).shape == (0,)


@pytest.mark.parametrize("limit", [0.0, -1.0, float("nan"), float("inf"), True, "50", None])
def test_bad_limit(limit):
    with pytest.raises(ParameterError, match="limit"):
        lin.saturation_describing_function(limit, [1.0])


@pytest.mark.parametrize(
    "amplitudes", [[-1.0], [float("nan")], [float("inf")], "a", [True], [1j], [[1.0], [1.0, 2.0]]]
)
def test_bad_amplitudes(amplitudes):
    with pytest.raises(ParameterError, match="amplitudes"):
        lin.saturation_describing_function(1.0, amplitudes)
