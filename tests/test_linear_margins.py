"""Tests of auvblocks.linear.margins: frequency responses and stability margins."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from auvblocks import linear as lin
from auvblocks.exceptions import ParameterError
from auvblocks.linear import margins as lm

W_CHECK = np.logspace(-3, 1.5, 25)
S = ct.tf("s")
#: an undamped oscillator: poles at +-1j, so L(j 1) is infinite
OSC = ct.ss([[0.0, 1.0], [-1.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], 0.0)


@pytest.fixture(scope="module")
def hover():
    d = lin.analysis_diagram()
    return d, lin.operating_point(d, "hover", 50.0)


@pytest.fixture(scope="module")
def heave(hover):
    d, op = hover
    return lin.loop_transfer(d, "tauc_Z", op)


# ------------------------------------------------------------------ against python-control


@pytest.mark.parametrize("k", [0.5, 1.0, 2.0])
def test_classical_margins_match_python_control(k):
    """k / (s (s + 1) (s + 2)): phase crossover at sqrt(2), gain margin 6 / k."""
    loop_tf = k / (S * (S + 1) * (S + 2))
    m = lin.loop_margins(ct.ss(loop_tf))
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(loop_tf)
    assert m.stable and m.note == ""
    np.testing.assert_allclose(m.gain_margin_db, 20 * np.log10(6 / k), rtol=1e-9)
    np.testing.assert_allclose(m.gain_margin_db, 20 * np.log10(gm), rtol=1e-9)
    np.testing.assert_allclose(m.phase_crossover_rad_s, np.sqrt(2), rtol=1e-9)
    np.testing.assert_allclose(m.phase_margin_deg, pm, rtol=1e-9)
    np.testing.assert_allclose(m.gain_crossover_rad_s, wgc, rtol=1e-9)
    np.testing.assert_allclose(wpc, np.sqrt(2), rtol=1e-9)
    np.testing.assert_allclose(m.delay_margin_s, np.radians(pm) / wgc, rtol=1e-9)


@pytest.mark.parametrize("channel", ["tauc_Z", "tauc_M", "u_y"])
def test_disk_and_delay_margins_of_the_diagram_loops(hover, channel):
    d, op = hover
    L = lin.loop_transfer(d, channel, op)
    m = lin.loop_margins(L)
    w = lin.default_omega()
    dm, dgm, dpm = ct.disk_margins(L, w)
    np.testing.assert_allclose(
        [m.disk_margin, m.disk_gain_margin_db, m.disk_phase_margin_deg], [dm, dgm, dpm], rtol=1e-9
    )
    # delay margin: the added delay brings L(j w_gc) exactly onto -1
    ph = np.angle(lin.frequency_response(L, [m.gain_crossover_rad_s])[0, 0, 0])
    np.testing.assert_allclose(ph - m.gain_crossover_rad_s * m.delay_margin_s, -np.pi, atol=1e-6)
    resp = lin.frequency_response(L, w)[0, 0]
    assert m.peak_sensitivity == pytest.approx(np.max(np.abs(1 / (1 + resp))), rel=1e-12)


def test_frequency_response_matches_python_control(heave):
    np.testing.assert_allclose(
        lin.frequency_response(heave, W_CHECK)[0, 0],
        np.asarray(heave(1j * W_CHECK)).reshape(-1),
        rtol=1e-9,
    )


def test_frequency_response_in_chunks_is_the_same(heave, monkeypatch):
    w = lin.default_omega()
    whole = lin.frequency_response(heave, w)
    monkeypatch.setattr(lm, "_CHUNK_ENTRIES", 7 * heave.nstates**2)
    np.testing.assert_array_equal(lin.frequency_response(heave, w), whole)


def test_frequency_response_of_a_static_gain():
    r = lin.frequency_response(ct.ss([], [], [], [[2.0]]), [1.0, 2.0])
    np.testing.assert_array_equal(r, np.full((1, 1, 2), 2.0 + 0j))


def test_mimo_loop(hover):
    d, op = hover
    L = lin.loop_transfer(d, ["tauc_Z", "tauc_M"], op)
    m = lin.loop_margins(L)
    assert m.stable and m.peak_sensitivity > 1
    assert m.gain_margin_db is None and m.phase_margin_deg is None
    try:
        import slycot  # noqa: F401
    except ImportError:
        assert m.disk_margin is None and "slycot" in m.note
    else:  # pragma: no cover - only with the mimo extra
        a = m.disk_margin  # measured 0.642, the heave loop's own disk margin
        assert 0 < a < 2
        assert m.disk_gain_margin_db == pytest.approx(20 * np.log10((2 + a) / (2 - a)))


def test_unstable_loop_is_flagged():
    m = lin.loop_margins(ct.ss(-2.0 / (S - 1)))  # closed loop pole at s = 3
    assert not m.stable and "unstable" in m.note


def test_grid_is_sorted_and_deduplicated(heave):
    w = lin.default_omega()
    assert lin.loop_margins(heave, np.r_[w[::-1], w[:10]]) == lin.loop_margins(heave, w)


# ------------------------------------------------------------------ poles on the grid


def test_frequency_response_is_nan_at_a_pole():
    r = lin.frequency_response(OSC, [0.5, 1.0, 2.0])[0, 0]
    np.testing.assert_allclose(r[[0, 2]], [1 / 0.75, -1 / 3])
    assert np.isnan(r[1])


def test_a_pole_on_the_grid_is_dropped():
    """Issue 10: a pole on the grid leaked numpy's LinAlgError."""
    w = np.sort(np.r_[np.logspace(-2, 2, 400), 1.0])
    m = lin.loop_margins(OSC, w)
    assert "1 grid frequency at poles of L dropped" in m.note
    # L(jw) = 1 / (1 - w^2): |L| = 1 at w = sqrt(2), where L = -1
    assert m.gain_crossover_rad_s == pytest.approx(np.sqrt(2), rel=1e-9)
    assert m.phase_margin_deg == pytest.approx(0.0, abs=1e-6)
    assert not m.stable


def test_no_crossover_is_sought_across_a_pole_on_the_axis():
    """The phase of 0.5 / (s (s^2 + 4)) jumps from -90 to +90 deg at w = 2: that is no
    phase crossover (python-control reports a gain margin of ~1e-12 there)."""
    L = ct.ss(0.5 / (S * (S**2 + 4)))
    for w in (lin.default_omega(), np.sort(np.r_[lin.default_omega(), 2.0])):
        m = lin.loop_margins(L, w)
        assert m.gain_margin_db is None and m.phase_crossover_rad_s is None


def test_a_grid_of_poles_only_is_refused():
    with pytest.raises(ParameterError, match="omega"):
        lin.loop_margins(OSC, [1.0, 1.0])
    with pytest.raises(ParameterError, match="omega leaves 1"):
        lin.loop_margins(OSC, [1.0, 2.0])


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    "omega",
    [
        -np.logspace(-2, 2, 100),
        np.linspace(0.0, 10.0, 100),
        [],
        [1.0],
        [np.nan, 1.0, 2.0],
        [np.inf, 1.0, 2.0],
        np.ones((3, 3)),
        "abc",
        [True, False],
        [1j, 2j],
        [[1.0], [1.0, 2.0]],
        [None, 1.0],
        5.0,
    ],
)
def test_bad_grid_names_omega(heave, omega):
    """Issue 10: negative, empty, NaN and non-1-D grids."""
    with pytest.raises(ParameterError, match="omega"):
        lin.loop_margins(heave, omega)


def test_grid_size_is_bounded(heave, monkeypatch):
    monkeypatch.setattr(lm, "MAX_GRID_POINTS", 100)
    with pytest.raises(ParameterError, match="omega must hold 2 to 100"):
        lin.loop_margins(heave, np.logspace(-2, 2, 101))


@pytest.mark.parametrize(
    "L, match",
    [
        (None, "ct.StateSpace"),
        (ct.tf(1, [1, 1]), "ct.StateSpace"),
        (ct.ss(-0.5, 1, 1, 0, 0.1), "continuous-time"),
        (ct.ss(np.nan, 1, 1, 0), "non-finite"),
        (ct.ss(-np.eye(2), np.ones((2, 2)), np.ones((1, 2)), 0), "square"),
        (ct.ss(-1.0, 1.0, 1.0, -1.0), "ill-posed"),
    ],
)
def test_a_bad_loop_is_refused_by_name(L, match):
    with pytest.raises(ParameterError, match=match):
        lin.loop_margins(L)


@pytest.mark.parametrize("omega", [[np.nan], "w", np.ones((2, 2)), [1j]])
def test_frequency_response_names_omega(heave, omega):
    with pytest.raises(ParameterError, match="omega"):
        lin.frequency_response(heave, omega)


@given(
    st.lists(
        st.one_of(
            st.floats(allow_nan=True, allow_infinity=True),
            st.floats(min_value=1e-6, max_value=1e6),
        ),
        max_size=12,
    )
)
def test_any_grid_gives_margins_or_names_omega(omega):
    try:
        m = lin.loop_margins(OSC, omega)
    except ParameterError as exc:
        assert "omega" in str(exc)
    else:
        assert m.peak_sensitivity is None or np.isfinite(m.peak_sensitivity)
