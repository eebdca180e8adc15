"""Fossen's kinematics and rigid-body helpers (auvblocks.model.gnc) against closed forms."""

# ruff: noqa: N802, N803, N806  (Fossen's matrix names)

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from auvblocks.exceptions import SingularityError
from auvblocks.model import gnc

EPS = np.finfo(float).eps

# Angles: roll and yaw anywhere; pitch kept 5 deg away from the +-90 deg singularity,
# where cond(T) ~ 1/cos(theta) <= 11.5 keeps round-off below the tolerances used below.
angle = st.floats(-np.pi, np.pi, allow_nan=False)
pitch = st.floats(np.radians(-85.0), np.radians(85.0), allow_nan=False)
coord = st.floats(-100.0, 100.0, allow_nan=False)
rate = st.floats(-2.0, 2.0, allow_nan=False)
vec3 = st.tuples(*(st.floats(-1e3, 1e3, allow_nan=False),) * 3).map(np.array)


@st.composite
def poses(draw):
    """eta = [x, y, z, phi, theta, psi] away from the pitch singularity."""
    return np.array([draw(coord), draw(coord), draw(coord), draw(angle), draw(pitch), draw(angle)])


@st.composite
def velocities(draw):
    """nu = [u, v, w, p, q, r] with moderate magnitudes [m/s, rad/s]."""
    return np.array([draw(rate) for _ in range(6)])


def Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# ---------------------------------------------------------------- Smtrx ---------
@given(vec3, vec3)
def test_smtrx_is_the_cross_product(a, b):
    # Same products, different summation order: the two differ by a few ulp of |a||b|.
    # max|a_i| max|b_j| bounds every product without squaring (norm() underflows at 1e-249).
    tol = 16 * EPS * (np.abs(a).max() * np.abs(b).max()) + 1e-300
    np.testing.assert_allclose(gnc.Smtrx(a) @ b, np.cross(a, b), rtol=0, atol=tol)


@given(vec3)
def test_smtrx_is_skew_symmetric(a):
    S = gnc.Smtrx(a)
    np.testing.assert_array_equal(S, -S.T)  # exact: entries are a_i and -a_i


# ---------------------------------------------------------------- Rzyx ----------
@given(angle, angle, angle)
def test_rzyx_is_a_rotation(phi, theta, psi):
    R = gnc.Rzyx(phi, theta, psi)
    # Entries are products of three sines/cosines: round-off ~ 10 eps.
    np.testing.assert_allclose(R @ R.T, np.eye(3), rtol=0, atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


@given(angle, angle, angle)
def test_rzyx_is_rz_ry_rx(phi, theta, psi):
    # Fossen Eq. 2.18: R = Rz(psi) Ry(theta) Rx(phi), from the elementary rotations.
    np.testing.assert_allclose(
        gnc.Rzyx(phi, theta, psi), Rz(psi) @ Ry(theta) @ Rx(phi), rtol=0, atol=1e-14
    )


# ---------------------------------------------------------------- T, J ----------
@given(angle, pitch)
def test_tzyx_inverts_the_euler_rate_map(phi, theta):
    # omega = e1 phi_dot + Rx(phi)^T e2 theta_dot + Rx(phi)^T Ry(theta)^T e3 psi_dot,
    # so T^-1 = [e1, Rx^T e2, Rx^T Ry^T e3] (columns); T is its inverse.
    e = np.eye(3)
    T_inv_def = np.column_stack([e[0], Rx(phi).T @ e[1], Rx(phi).T @ Ry(theta).T @ e[2]])
    np.testing.assert_allclose(gnc.Tzyx_inv(phi, theta), T_inv_def, rtol=0, atol=1e-14)
    # |T| <= 1/cos(85 deg) ~ 11.5, so the product carries round-off ~ 1e-14.
    np.testing.assert_allclose(gnc.Tzyx(phi, theta) @ T_inv_def, np.eye(3), rtol=0, atol=1e-12)


@given(poses())
def test_J_has_the_block_structure_of_its_definition(eta):
    _, _, _, phi, theta, psi = eta
    Jm = gnc.J(eta)
    assert Jm.shape == (6, 6)
    np.testing.assert_array_equal(Jm[:3, :3], gnc.Rzyx(phi, theta, psi))
    np.testing.assert_array_equal(Jm[3:, 3:], gnc.Tzyx(phi, theta))
    np.testing.assert_array_equal(Jm[:3, 3:], 0.0)
    np.testing.assert_array_equal(Jm[3:, :3], 0.0)
    # J does not depend on position
    np.testing.assert_array_equal(Jm, gnc.J(np.r_[0.0, 0.0, 0.0, eta[3:]]))


@given(poses())
def test_J_times_J_inv_is_identity(eta):
    # cond(J) <= ~11.5 for |theta| <= 85 deg: round-off ~ 1e-14; 1e-12 leaves margin.
    np.testing.assert_allclose(gnc.J(eta) @ gnc.J_inv(eta), np.eye(6), rtol=0, atol=1e-12)
    np.testing.assert_allclose(gnc.J_inv(eta) @ gnc.J(eta), np.eye(6), rtol=0, atol=1e-12)


def test_J_at_zero_attitude_is_identity():
    np.testing.assert_allclose(gnc.J(np.zeros(6)), np.eye(6), rtol=0, atol=0)


def _central_difference(f, eta, nu, h=1e-6):
    # d/dt f(eta(t)) along eta_dot = J(eta) nu. Truncation O(h^2 |f'''|) ~ 1e-11 and
    # round-off ~ eps |f| / h ~ 1e-9 for |f| <= ~12 (|theta| <= 85 deg).
    eta_dot = gnc.J(eta) @ nu
    return (f(eta + h * eta_dot) - f(eta - h * eta_dot)) / (2 * h)


@given(poses(), velocities())
def test_J_dot_matches_a_finite_difference(eta, nu):
    fd = _central_difference(gnc.J, eta, nu)
    # Entries of J_dot grow like |nu| / cos(theta)^2 ~ 260 at 85 deg; 1e-6 absolute is
    # three orders above the finite-difference error estimated above.
    np.testing.assert_allclose(gnc.J_dot(eta, nu), fd, rtol=1e-6, atol=1e-6)


@given(poses(), velocities())
def test_J_inv_dot_matches_a_finite_difference(eta, nu):
    fd = _central_difference(gnc.J_inv, eta, nu)
    np.testing.assert_allclose(gnc.J_inv_dot(eta, nu), fd, rtol=1e-6, atol=1e-6)


@given(poses(), velocities())
def test_J_inv_dot_is_minus_Jinv_Jdot_Jinv(eta, nu):
    Ji = gnc.J_inv(eta)
    # Three products of matrices with norm <= ~260: round-off ~ 1e-11 relative to that.
    np.testing.assert_allclose(
        gnc.J_inv_dot(eta, nu), -Ji @ gnc.J_dot(eta, nu) @ Ji, rtol=1e-9, atol=1e-9
    )


# ---------------------------------------------------------------- singularity ----
SINGULAR = [
    ("Tzyx", lambda th: gnc.Tzyx(0.3, th)),
    ("J", lambda th: gnc.J([0, 0, 0, 0.3, th, -0.2])),
    ("J_inv", lambda th: gnc.J_inv([0, 0, 0, 0.3, th, -0.2])),
    ("J_dot", lambda th: gnc.J_dot([0, 0, 0, 0.3, th, -0.2], [1, 0, 0, 0.1, 0.2, 0.3])),
    ("J_inv_dot", lambda th: gnc.J_inv_dot([0, 0, 0, 0.3, th, -0.2], [1, 0, 0, 0.1, 0.2, 0.3])),
]


@pytest.mark.parametrize(
    "theta", [np.pi / 2, -np.pi / 2, 3 * np.pi / 2], ids=["+90deg", "-90deg", "270deg"]
)
@pytest.mark.parametrize("name, call", SINGULAR, ids=[s[0] for s in SINGULAR])
def test_singularity_raises(name, call, theta):
    with pytest.raises(SingularityError, match="90"):
        call(theta)


@pytest.mark.parametrize("name, call", SINGULAR, ids=[s[0] for s in SINGULAR])
def test_just_off_the_singularity_is_finite(name, call):
    # 1e-6 rad from 90 deg: cos(theta) = 1e-6 >> PITCH_SINGULARITY_TOL, so a finite value.
    assert np.all(np.isfinite(call(np.pi / 2 - 1e-6)))


def test_tzyx_inv_is_finite_at_the_singularity():
    # Documented: T^-1 has a finite value at 90 deg (it is rank deficient there).
    Ti = gnc.Tzyx_inv(0.3, np.pi / 2)
    assert np.all(np.isfinite(Ti))
    assert np.linalg.matrix_rank(Ti) == 2


# ---------------------------------------------------------------- m2c -----------
@st.composite
def spd_matrices(draw):
    """Random symmetric positive-definite 6x6 M = A A^T + I with |A_ij| <= 10."""
    A = np.array([[draw(st.floats(-10, 10, allow_nan=False)) for _ in range(6)] for _ in range(6)])
    return A @ A.T + np.eye(6)


@given(spd_matrices(), velocities())
def test_m2c_does_no_work(M, nu):
    C = gnc.m2c(M, nu)
    # |C| <= |M| |nu|; nu^T C nu cancels terms of size |M| |nu|^3 <= 600 * 5^3: round-off
    # is ~1e3 eps * |M| |nu|^3.
    scale = np.linalg.norm(M) * np.linalg.norm(nu) ** 3 + 1.0
    assert abs(nu @ C @ nu) <= 1e3 * EPS * scale


@given(spd_matrices(), velocities())
def test_m2c_is_skew_symmetric(M, nu):
    C = gnc.m2c(M, nu)
    np.testing.assert_allclose(C, -C.T, rtol=0, atol=0)  # built from S(.) blocks: exact


def test_m2c_closed_form_diagonal_mass():
    # Diagonal M = diag(m, m, m, Ix, Iy, Iz), nu = [u, 0, 0, 0, q, 0]:
    # C12 = -m S(v1) with v1 = [u, 0, 0], C22 = -S(I omega) with I omega = [0, Iy q, 0].
    m, Ix, Iy, Iz, u, q = 10.0, 1.0, 2.0, 3.0, 1.5, 0.4
    C = gnc.m2c(np.diag([m, m, m, Ix, Iy, Iz]), [u, 0, 0, 0, q, 0])
    expected = np.zeros((6, 6))
    expected[:3, 3:] = -gnc.Smtrx([m * u, 0, 0])
    expected[3:, :3] = -gnc.Smtrx([m * u, 0, 0])
    expected[3:, 3:] = -gnc.Smtrx([0, Iy * q, 0])
    np.testing.assert_allclose(C, expected, rtol=0, atol=1e-15)
    # the resulting force: Munk moment C nu = [0, 0, -m u q ... ] checked from the cross
    # product: C21 v1 = -S(m v1) v1 = 0; C12 omega = -(m v1) x omega = [0, 0, -m u q]
    np.testing.assert_allclose((C @ [u, 0, 0, 0, q, 0])[:3], [0, 0, -m * u * q], atol=1e-15)


def test_m2c_uses_the_symmetric_part():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(6, 6))
    M = A @ A.T + 6 * np.eye(6)
    skew = rng.normal(size=(6, 6))
    skew = skew - skew.T
    nu = rng.normal(size=6)
    np.testing.assert_allclose(gnc.m2c(M + skew, nu), gnc.m2c(M, nu), rtol=0, atol=1e-12)


def test_m2c_does_not_mutate_its_arguments():
    M = np.diag([1.0, 2, 3, 4, 5, 6]) + 0.1
    nu = np.arange(6.0)
    M0, nu0 = M.copy(), nu.copy()
    gnc.m2c(M, nu)
    np.testing.assert_array_equal(M, M0)
    np.testing.assert_array_equal(nu, nu0)


# ---------------------------------------------------------------- gvect ---------
def _gvect_definition(W, B, theta, phi, r_bg, r_bb):
    """Fossen Eq. 4.5: g = -[f_g + f_b; r_g x f_g + r_b x f_b], f_g = R^T [0, 0, W],
    f_b = -R^T [0, 0, B] (NED, z down; yaw does not enter)."""
    R = gnc.Rzyx(phi, theta, 0.0)
    f_g = R.T @ [0.0, 0.0, W]
    f_b = -R.T @ [0.0, 0.0, B]
    return -np.r_[f_g + f_b, np.cross(r_bg, f_g) + np.cross(r_bb, f_b)]


small = st.floats(-0.5, 0.5, allow_nan=False)
weight = st.floats(0.0, 5000.0, allow_nan=False)
small3 = st.tuples(small, small, small).map(np.array)


@given(weight, weight, angle, angle, small3, small3)
def test_gvect_matches_its_definition(W, B, theta, phi, r_bg, r_bb):
    # |g| <= ~2 * 5000 * 1.5: round-off ~ 1e4 * 10 eps ~ 1e-11.
    np.testing.assert_allclose(
        gnc.gvect(W, B, theta, phi, r_bg, r_bb),
        _gvect_definition(W, B, theta, phi, r_bg, r_bb),
        rtol=0,
        atol=1e-9,
    )


@given(weight, angle, angle)
def test_gvect_is_zero_when_neutral_and_centred(W, theta, phi):
    g = gnc.gvect(W, W, theta, phi, np.zeros(3), np.zeros(3))
    np.testing.assert_array_equal(g, 0.0)  # every term has a factor (W - B) or r = 0


@pytest.mark.parametrize(
    "W, B, theta, phi, r_bg, r_bb, expected",
    [
        # heavy body, level: net weight pushes down (+z), so g_Z = -(W - B)
        (100.0, 80.0, 0.0, 0.0, (0, 0, 0), (0, 0, 0), (0, 0, -20.0, 0, 0, 0)),
        # neutral, centre of gravity 0.1 m below buoyancy, pitched 30 deg: righting moment
        # g_M = z_g W sin(theta) opposes the pitch (Fossen's BG_z W sin(theta))
        (1000.0, 1000.0, np.pi / 6, 0.0, (0, 0, 0.1), (0, 0, 0), (0, 0, 0, 0, 50.0, 0)),
        # same, rolled 30 deg: g_K = z_g W cos(theta) sin(phi)
        (1000.0, 1000.0, 0.0, np.pi / 6, (0, 0, 0.1), (0, 0, 0), (0, 0, 0, 50.0, 0, 0)),
        # neutral, centre of gravity 0.2 m ahead of buoyancy, level: nose-down moment
        (500.0, 500.0, 0.0, 0.0, (0.2, 0, 0), (0, 0, 0), (0, 0, 0, 0, 100.0, 0)),
    ],
)
def test_gvect_closed_forms(W, B, theta, phi, r_bg, r_bb, expected):
    np.testing.assert_allclose(
        gnc.gvect(W, B, theta, phi, r_bg, r_bb), expected, rtol=1e-12, atol=1e-12
    )


# ---------------------------------------------------------------- shapes ---------
@pytest.mark.parametrize(
    "call",
    [
        lambda: gnc.Smtrx([1.0, 2.0]),
        lambda: gnc.J(np.zeros(5)),
        lambda: gnc.J_dot(np.zeros(6), np.zeros(3)),
        lambda: gnc.m2c(np.eye(3), np.zeros(6)),
        lambda: gnc.gvect(1.0, 1.0, 0.0, 0.0, np.zeros(2), np.zeros(3)),
    ],
    ids=["Smtrx", "J", "J_dot", "m2c", "gvect"],
)
def test_wrong_shapes_raise(call):
    from auvblocks.exceptions import ParameterError

    with pytest.raises(ParameterError, match="shape"):
        call()
