"""Parameter sets (auvblocks.model.params): Table 2 exactly, validation, immutability."""

# ruff: noqa: N802, N806

import dataclasses
import math

import numpy as np
import pytest

from auvblocks.exceptions import ParameterError
from auvblocks.model.params import PAPER_M, Gains, Vehicle, paper_gains, paper_vehicle

# Table 2 of Macatangay et al. (2023), as restated in spec/EQUATIONS.md, typed in here
# independently of the library's constants.
TABLE2_M = [
    [132.6, 3, 4, 0, 0, 0],
    [3, 584.8, 1, 0, 0, 0],
    [4, 1, 494, 0, 0, 0],
    [0, 0, 0, 22.7, 6, 12],
    [0, 0, 0, 6, 233.4, 9],
    [0, 0, 0, 12, 9, 203.3],
]
TABLE2_VEHICLE = {
    "D_lin": [1.5, 7.5, 5.5, 1, 35, 40],
    "D_quad": [33, 341.8, 285.5, 10, 352, 437],
    "L_f": 1.0,
    "L_a": 1.5,
    "F_lim": 50.0,
    "M_lim": 30.0,
    # Eqs. 37-39: 1/(1 + 0.3 s + 0.0125 s^2) and 1/(1 + 0.6 s + 0.05 s^2)
    "thruster_tf": (0.3, 0.0125),
    "surface_tf": (0.6, 0.05),
}
TABLE2_GAINS = {
    "Kp": [0, 0, 1, 0, 10, 0],
    "Lambda": [0, 0, 0.01, 0, 1, 0],
    "Kd": [0, 0, 5, 0, 50, 0],
    "gamma": 0.0,
    "k_f": 15.0,
    "k_a": 15.0,
    "k_y": 25.0,
    "lam": 0.1,
}


def test_paper_vehicle_mass_matrix_is_table_2():
    # exact equality: the numbers are decimal literals parsed the same way on both sides
    np.testing.assert_array_equal(paper_vehicle().M, np.array(TABLE2_M, dtype=float))
    np.testing.assert_array_equal(np.array(PAPER_M), np.array(TABLE2_M, dtype=float))


@pytest.mark.parametrize("field, expected", TABLE2_VEHICLE.items(), ids=list(TABLE2_VEHICLE))
def test_paper_vehicle_is_table_2(field, expected):
    value = getattr(paper_vehicle(), field)
    np.testing.assert_array_equal(np.asarray(value, dtype=float), np.asarray(expected, float))


def test_paper_vehicle_has_no_restoring_forces():
    # The paper simulates with g = 0: W = B = 0 and both centres at the origin.
    v = paper_vehicle()
    assert (v.W, v.B) == (0.0, 0.0)
    np.testing.assert_array_equal(v.r_bg, 0.0)
    np.testing.assert_array_equal(v.r_bb, 0.0)


def test_paper_vehicle_limits_vector():
    np.testing.assert_array_equal(paper_vehicle().limits, [50.0, 50.0, 30.0])


@pytest.mark.parametrize("field, expected", TABLE2_GAINS.items(), ids=list(TABLE2_GAINS))
def test_paper_gains_are_table_2(field, expected):
    value = getattr(paper_gains(), field)
    np.testing.assert_array_equal(np.asarray(value, dtype=float), np.asarray(expected, float))


def test_paper_gains_k_vector_and_eps():
    g = paper_gains()
    np.testing.assert_array_equal(g.k, [15.0, 15.0, 25.0])
    assert g.eps == 1e-6  # this toolkit's regularisation, documented in EQUATIONS.md


def test_damping_is_table_2_form():
    # D(nu) = diag(d_l) + diag(d_q * |nu|), evaluated at a nu with mixed signs
    v = paper_vehicle()
    nu = np.array([1.0, -2.0, 0.5, -0.1, 0.2, 0.0])
    expected = np.diag(
        np.array(TABLE2_VEHICLE["D_lin"]) + np.array(TABLE2_VEHICLE["D_quad"]) * np.abs(nu)
    )
    np.testing.assert_allclose(v.damping(nu), expected, rtol=1e-15, atol=0)


# ------------------------------------------------------------------ validation ----
NON_SYMMETRIC = np.array(TABLE2_M, dtype=float)
NON_SYMMETRIC[0, 1] = 5.0  # M[1, 0] stays 3: asymmetry 2
INDEFINITE = np.array(TABLE2_M, dtype=float)
INDEFINITE[3, 3] = -22.7  # symmetric, one negative eigenvalue
SINGULAR = np.array(TABLE2_M, dtype=float)
SINGULAR[3:, 3:] = 0.0  # symmetric, positive semi-definite only

BAD_VEHICLES = [
    # (change, field named in the message, value quoted in the message)
    ({"M": NON_SYMMETRIC}, "Vehicle.M", "symmetric"),
    ({"M": INDEFINITE}, "Vehicle.M", "positive definite"),
    ({"M": SINGULAR}, "Vehicle.M", "positive definite"),
    ({"M": np.eye(5)}, "Vehicle.M", "(5, 5)"),
    ({"F_lim": 0.0}, "Vehicle.F_lim", "0.0"),
    ({"F_lim": -50.0}, "Vehicle.F_lim", "-50.0"),
    ({"M_lim": 0.0}, "Vehicle.M_lim", "0.0"),
    ({"M_lim": -1.5}, "Vehicle.M_lim", "-1.5"),
    ({"L_f": -1.0}, "Vehicle.L_f", "-1.0"),
    ({"L_a": 0.0}, "Vehicle.L_a", "0.0"),
    ({"F_lim": math.nan}, "Vehicle.F_lim", "nan"),
    ({"M_lim": math.inf}, "Vehicle.M_lim", "inf"),
    ({"D_lin": [1.5, 7.5, -5.5, 1, 35, 40]}, "Vehicle.D_lin", "-5.5"),
    ({"D_quad": [33, 341.8, 285.5, 10, math.nan, 437]}, "Vehicle.D_quad", "nan"),
    ({"thruster_tf": (0.3, -0.0125)}, "Vehicle.thruster_tf", "-0.0125"),
    ({"surface_tf": (0.6,)}, "Vehicle.surface_tf", "0.6"),
    # a scalar or None where the pair (a1, a2) belongs: was a bare TypeError (fixed)
    ({"thruster_tf": 0.3}, "Vehicle.thruster_tf", "0.3"),
    ({"surface_tf": None}, "Vehicle.surface_tf", "None"),
    ({"surface_tf": "ab"}, "Vehicle.surface_tf", "'ab'"),
    ({"W": -1.0}, "Vehicle.W", "-1.0"),
    ({"F_lim": "fifty"}, "Vehicle.F_lim", "fifty"),
]


@pytest.mark.parametrize(
    "change, field, value", BAD_VEHICLES, ids=[f"{f}={v}" for _, f, v in BAD_VEHICLES]
)
def test_bad_vehicle_raises_naming_field_and_value(change, field, value):
    with pytest.raises(ParameterError) as info:
        paper_vehicle().replace(**change)
    msg = str(info.value)
    assert field in msg
    assert value in msg


def test_non_symmetric_message_quotes_the_asymmetry():
    with pytest.raises(ParameterError, match=r"Vehicle\.M.*symmetric.* 2\b"):
        paper_vehicle().replace(M=NON_SYMMETRIC)


def test_indefinite_message_quotes_the_eigenvalue():
    smallest = np.linalg.eigvalsh(INDEFINITE).min()
    with pytest.raises(ParameterError, match=f"{smallest:.6g}"):
        paper_vehicle().replace(M=INDEFINITE)


def _with(vec, i, value):
    out = list(vec)
    out[i] = value
    return out


BAD_GAINS = [
    ({"Kp": _with(TABLE2_GAINS["Kp"], 2, -1.0)}, "Gains.Kp", "-1.0"),
    ({"Lambda": _with(TABLE2_GAINS["Lambda"], 4, -0.5)}, "Gains.Lambda", "-0.5"),
    ({"Kd": _with(TABLE2_GAINS["Kd"], 2, -5.0)}, "Gains.Kd", "-5.0"),
    ({"Kp": _with(TABLE2_GAINS["Kp"], 4, math.nan)}, "Gains.Kp", "nan"),
    ({"Kd": _with(TABLE2_GAINS["Kd"], 4, math.inf)}, "Gains.Kd", "inf"),
    ({"Lambda": [0, 0, 0.01]}, "Gains.Lambda", "(3,)"),
    ({"gamma": -0.1}, "Gains.gamma", "-0.1"),
    ({"gamma": math.nan}, "Gains.gamma", "nan"),
    ({"k_f": -15.0}, "Gains.k_f", "-15.0"),
    ({"k_a": math.nan}, "Gains.k_a", "nan"),
    ({"k_y": -25.0}, "Gains.k_y", "-25.0"),
    ({"lam": 0.0}, "Gains.lam", "0.0"),
    ({"lam": math.nan}, "Gains.lam", "nan"),
    ({"eps": -1e-6}, "Gains.eps", "-1e-06"),
    ({"eps": math.nan}, "Gains.eps", "nan"),
]


@pytest.mark.parametrize(
    "change, field, value", BAD_GAINS, ids=[f"{f}={v}" for _, f, v in BAD_GAINS]
)
def test_bad_gains_raise_naming_field_and_value(change, field, value):
    with pytest.raises(ParameterError) as info:
        paper_gains().replace(**change)
    msg = str(info.value)
    assert field in msg
    assert value in msg


def test_parameter_error_is_a_value_error():
    # Callers catching ValueError (numpy habit) still catch it.
    with pytest.raises(ValueError):
        paper_gains().replace(gamma=-1.0)


@pytest.mark.parametrize("change", [{"gamma": 0.5}, {"k_y": 0.0}, {"eps": 1e-2}])
def test_valid_gain_changes_are_accepted(change):
    # Control case for the table above: valid values go through replace() unchanged.
    g = paper_gains().replace(**change)
    ((field, value),) = change.items()
    assert getattr(g, field) == value


# ------------------------------------------------------------------ immutability --
@pytest.mark.parametrize(
    "make, field",
    [
        (paper_vehicle, "M"),
        (paper_vehicle, "D_lin"),
        (paper_vehicle, "D_quad"),
        (paper_vehicle, "r_bg"),
        (paper_vehicle, "r_bb"),
        (paper_gains, "Kp"),
        (paper_gains, "Lambda"),
        (paper_gains, "Kd"),
    ],
)
def test_arrays_are_read_only(make, field):
    a = getattr(make(), field)
    assert not a.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        a[0] = 123.0


@pytest.mark.parametrize("make, field", [(paper_vehicle, "F_lim"), (paper_gains, "lam")])
def test_fields_cannot_be_reassigned(make, field):
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(make(), field, 1.0)


def test_arrays_are_copied_from_the_caller():
    # Mutating the caller's array afterwards must not change the frozen parameters.
    M = np.array(TABLE2_M, dtype=float)
    Kp = np.array(TABLE2_GAINS["Kp"], dtype=float)
    v = Vehicle(M=M, D_lin=TABLE2_VEHICLE["D_lin"], D_quad=TABLE2_VEHICLE["D_quad"])
    g = Gains(Kp=Kp, Lambda=TABLE2_GAINS["Lambda"], Kd=TABLE2_GAINS["Kd"])
    M[0, 0] = -1.0
    Kp[2] = 99.0
    assert v.M[0, 0] == 132.6
    assert g.Kp[2] == 1.0


def test_replace_returns_a_new_validated_copy():
    v = paper_vehicle()
    w = v.replace(F_lim=40.0)
    assert (v.F_lim, w.F_lim) == (50.0, 40.0)
    np.testing.assert_array_equal(w.M, v.M)


# ------------------------------------------- one error family (issues 7 and 10) ----
WRONG_TYPES_AND_VALUES = [
    # (change, field named in the message, value quoted in the message)
    ({"L_f": "1.0"}, "Vehicle.L_f", "'1.0'"),
    ({"L_f": True}, "Vehicle.L_f", "True"),
    ({"F_lim": True}, "Vehicle.F_lim", "True"),
    ({"F_lim": "50"}, "Vehicle.F_lim", "'50'"),
    ({"F_lim": np.True_}, "Vehicle.F_lim", "True"),
    ({"M_lim": 1 + 2j}, "Vehicle.M_lim", "(1+2j)"),
    ({"L_a": np.array([1.5])}, "Vehicle.L_a", "array([1.5])"),
    ({"L_a": None}, "Vehicle.L_a", "None"),
    ({"W": math.nan}, "Vehicle.W", "nan"),
    ({"B": -math.inf}, "Vehicle.B", "-inf"),
    ({"surface_ref_speed": 0.0}, "Vehicle.surface_ref_speed", "0.0"),
    ({"thruster_tf": (True, 0.0125)}, "Vehicle.thruster_tf", "True"),
    ({"thruster_tf": ("0.3", 0.0125)}, "Vehicle.thruster_tf", "'0.3'"),
    ({"surface_tf": (0.6, math.nan)}, "Vehicle.surface_tf", "nan"),
    ({"surface_tf": {"a1": 0.6, "a2": 0.05}}, "Vehicle.surface_tf", "'a1'"),
    # arrays: bool, str and object dtypes, wrong shapes, non-finite entries
    ({"M": np.eye(6, dtype=bool)}, "Vehicle.M", "bool"),
    ({"M": [["1"] * 6] * 6}, "Vehicle.M", "<U1"),
    ({"M": np.full((6, 6), None)}, "Vehicle.M", "object"),
    ({"M": np.where(np.eye(6) > 0, math.inf, 0.0)}, "Vehicle.M", "inf"),
    ({"D_lin": [True] * 6}, "Vehicle.D_lin", "bool"),
    ({"D_lin": "1.5, 7.5"}, "Vehicle.D_lin", "'1.5, 7.5'"),
    ({"D_quad": [1.0] * 5}, "Vehicle.D_quad", "(5,)"),
    ({"D_quad": [[1.0] * 6]}, "Vehicle.D_quad", "(1, 6)"),
    ({"D_lin": [1.0, [2.0], 3, 4, 5, 6]}, "Vehicle.D_lin", "[2.0]"),
    ({"r_bg": [0.0, 0.0, math.nan]}, "Vehicle.r_bg", "nan"),
    ({"r_bb": [0.0, 0.0]}, "Vehicle.r_bb", "(2,)"),
    ({"r_bb": np.zeros(3, dtype=bool)}, "Vehicle.r_bb", "bool"),
    ({"r_bg": np.zeros(3, dtype=complex)}, "Vehicle.r_bg", "complex"),
]


@pytest.mark.parametrize(
    "change, field, value",
    WRONG_TYPES_AND_VALUES,
    ids=[f"{f}={v}" for _, f, v in WRONG_TYPES_AND_VALUES],
)
def test_wrong_vehicle_types_raise_parameter_error(change, field, value):
    with pytest.raises(ParameterError) as info:
        paper_vehicle().replace(**change)
    msg = str(info.value)
    assert field in msg
    assert value in msg
    assert "must be" in msg  # says what was expected


# Non-physical values that made a run hang or overflow (issue 10): refused when built.
OUT_OF_BOUNDS_VEHICLES = [
    ({"thruster_tf": (1e-9, 1e-12)}, "Vehicle.thruster_tf", "1e-09"),
    ({"surface_tf": (0.6, 1e-9)}, "Vehicle.surface_tf", "1e-09"),
    ({"thruster_tf": (2e3, 0.0125)}, "Vehicle.thruster_tf", "2000.0"),
    ({"thruster_tf": (1.0, 1e-5)}, "Vehicle.thruster_tf", "rad/s"),  # a 1e5 rad/s pole
    ({"W": 1e12, "B": 1e12}, "Vehicle.W", "1000000000000.0"),
    ({"B": 1e12}, "Vehicle.B", "1000000000000.0"),
    ({"F_lim": 1e10}, "Vehicle.F_lim", "10000000000.0"),
    ({"M_lim": 1e300}, "Vehicle.M_lim", "1e+300"),
    ({"L_f": 1e4}, "Vehicle.L_f", "10000.0"),
    ({"D_quad": [1e10] * 6}, "Vehicle.D_quad", "10000000000.0"),
    ({"M": np.eye(6) * 1e12}, "Vehicle.M", "1000000000000.0"),
    ({"r_bg": [0.0, 0.0, 1e6]}, "Vehicle.r_bg", "1000000.0"),
    ({"surface_ref_speed": 1e3}, "Vehicle.surface_ref_speed", "1000.0"),
]


@pytest.mark.parametrize(
    "change, field, value",
    OUT_OF_BOUNDS_VEHICLES,
    ids=[f"{f}={v}" for _, f, v in OUT_OF_BOUNDS_VEHICLES],
)
def test_out_of_bounds_vehicle_raises_at_construction(change, field, value):
    with pytest.raises(ParameterError) as info:
        paper_vehicle().replace(**change)
    msg = str(info.value)
    assert field in msg
    assert value in msg


def test_issue_10_reproducers_raise_when_built():
    v = paper_vehicle()
    fields = {f.name: getattr(v, f.name) for f in dataclasses.fields(v)}
    with pytest.raises(ParameterError, match=r"Vehicle\.thruster_tf"):
        Vehicle(**{**fields, "thruster_tf": (1e-9, 1e-12)})
    with pytest.raises(ParameterError, match=r"Vehicle\.W"):
        Vehicle(**{**fields, "W": 1e12, "B": 1e12})
    g = paper_gains()
    with pytest.raises(ParameterError, match=r"Gains\.Kd"):
        g.replace(Kd=[0, 0, 1e300, 0, 50, 0])
    with pytest.raises(ParameterError, match=r"Gains\.Kd"):
        g.replace(Kd=1e300)  # a scalar where the diagonal belongs


@pytest.mark.parametrize(
    "change",
    [
        {"thruster_tf": (1e-6, 1e-6)},
        {"thruster_tf": (0.06, 0.0025)},  # the fast-actuator vehicle of issue 10
        {"surface_tf": (1e3, 1e3)},
        {"F_lim": 1e9, "M_lim": 1e9},
        {"W": 1e9, "B": 1e9},
        {"L_f": 1e3},
        {"F_lim": 50, "L_f": np.float32(1.0), "W": np.int64(3)},
        {"D_lin": np.arange(6)},
    ],
    ids=str,
)
def test_values_at_the_bounds_and_numpy_scalars_are_accepted(change):
    v = paper_vehicle().replace(**change)
    for name, value in change.items():
        got = getattr(v, name)
        np.testing.assert_array_equal(np.asarray(got, float), np.asarray(value, float))
        if np.ndim(value) == 0:
            assert type(got) is float


WRONG_GAINS = [
    ({"gamma": True}, "Gains.gamma", "True"),
    ({"k_f": "15"}, "Gains.k_f", "'15'"),
    ({"k_y": np.False_}, "Gains.k_y", "False"),
    ({"lam": None}, "Gains.lam", "None"),
    ({"eps": math.inf}, "Gains.eps", "inf"),
    ({"Kp": [True] * 6}, "Gains.Kp", "bool"),
    ({"Lambda": ["0"] * 6}, "Gains.Lambda", "<U1"),
    ({"Kd": np.zeros(6, dtype=object)}, "Gains.Kd", "object"),
    ({"Kd": np.zeros((6, 1))}, "Gains.Kd", "(6, 1)"),
    ({"Kp": [0, 0, 1e10, 0, 10, 0]}, "Gains.Kp", "10000000000.0"),
    ({"Lambda": [0, 0, 0.01, 0, 1e300, 0]}, "Gains.Lambda", "1e+300"),
    ({"gamma": 1e10}, "Gains.gamma", "10000000000.0"),
    ({"k_a": 1e300}, "Gains.k_a", "1e+300"),
    ({"lam": 1e10}, "Gains.lam", "10000000000.0"),
    ({"eps": 1e10}, "Gains.eps", "10000000000.0"),
]


@pytest.mark.parametrize(
    "change, field, value", WRONG_GAINS, ids=[f"{f}={v}" for _, f, v in WRONG_GAINS]
)
def test_wrong_gains_raise_parameter_error(change, field, value):
    with pytest.raises(ParameterError) as info:
        paper_gains().replace(**change)
    msg = str(info.value)
    assert field in msg
    assert value in msg


@pytest.mark.parametrize("make", [paper_vehicle, paper_gains])
def test_replace_with_an_unknown_field_is_a_parameter_error(make):
    obj = make()
    with pytest.raises(ParameterError, match=rf"{type(obj).__name__} has no field.*'F_limit'"):
        obj.replace(F_limit=40.0)


def test_damping_checks_its_argument():
    with pytest.raises(ParameterError, match=r"nu .*\(6,\)"):
        paper_vehicle().damping([1.0, 2.0])
