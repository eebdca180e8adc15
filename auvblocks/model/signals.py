"""The names of every signal in the auvblocks diagrams.

Names follow Fossen: ``eta = [x, y, z, phi, theta, psi]`` (inertial, NED,
``z`` positive down, ``theta`` positive nose-up) and ``nu = [u, v, w, p, q, r]``
(body frame). Suffixes: ``_d`` desired, ``_dot`` rate, ``_ddot`` second rate,
``c`` commanded (``tauc_*``), ``_hat`` estimate.

==================  =====================================================  ==========
signal              meaning                                                unit
==================  =====================================================  ==========
x y z               inertial position (NED)                                m
phi theta psi       roll, pitch, yaw (zyx Euler angles)                    rad
u v w               body linear velocity                                   m/s
p q r               body angular velocity                                  rad/s
tau_X ... tau_N     generalised force acting on the hull (Eq. 13)          N, N m
tauc_X ... tauc_N   generalised force commanded by the control law         N, N m
Delta_X ... _N      inertial-frame disturbance (Eq. 1)                     N, N m
u_f u_a u_y         actuator commands after allocation (Eq. 14/18)         N, N, N m
F_f F_a M_y         actuator outputs: front, aft thruster, surface         N, N, N m
F_f_dot ...         actuator output rates                                  N/s, N m/s
health_f/_a/_y      1 while the actuator works, 0 once it has failed       -
delta               detected fault state: 0 none, 1 aft, 2 surface         -
X_main              surge force of the main thruster (flight, Figure 3)    N
<eta>_d             reference position/attitude                            m, rad
<eta>_d_dot         reference rate                                         m/s, rad/s
<eta>_d_ddot        reference acceleration                                 m/s^2, rad/s^2
==================  =====================================================  ==========
"""

from __future__ import annotations

ETA = ("x", "y", "z", "phi", "theta", "psi")
NU = ("u", "v", "w", "p", "q", "r")
DOF = ("X", "Y", "Z", "K", "M", "N")
TAU = tuple(f"tau_{d}" for d in DOF)
TAUC = tuple(f"tauc_{d}" for d in DOF)
DELTA = tuple(f"Delta_{d}" for d in DOF)
ETA_D = tuple(f"{e}_d" for e in ETA)
ETA_D_DOT = tuple(f"{e}_d_dot" for e in ETA)
ETA_D_DDOT = tuple(f"{e}_d_ddot" for e in ETA)
ACTUATORS = ("f", "a", "y")
COMMANDS = ("u_f", "u_a", "u_y")
OUTPUTS = ("F_f", "F_a", "M_y")
RATES = ("F_f_dot", "F_a_dot", "M_y_dot")
HEALTH = ("health_f", "health_a", "health_y")
DELTA_SIGNAL = "delta"
MAIN_THRUST = "X_main"


def _units() -> dict[str, str]:
    force = {"X": "N", "Y": "N", "Z": "N", "K": "N m", "M": "N m", "N": "N m"}
    units = dict.fromkeys(("x", "y", "z"), "m") | dict.fromkeys(("phi", "theta", "psi"), "rad")
    units |= dict.fromkeys(("u", "v", "w"), "m/s") | dict.fromkeys(("p", "q", "r"), "rad/s")
    for prefix in ("tau", "tauc", "Delta"):
        units |= {f"{prefix}_{d}": force[d] for d in DOF}
    units |= {"u_f": "N", "u_a": "N", "u_y": "N m", "F_f": "N", "F_a": "N", "M_y": "N m"}
    units |= {"F_f_dot": "N/s", "F_a_dot": "N/s", "M_y_dot": "N m/s"}
    units |= dict.fromkeys(HEALTH, "-") | {DELTA_SIGNAL: "-", MAIN_THRUST: "N"}
    for e in ETA:
        unit = units[e]
        units |= {f"{e}_d": unit, f"{e}_d_dot": f"{unit}/s", f"{e}_d_ddot": f"{unit}/s^2"}
    return units


#: Signal name -> unit, as in the table above (SI; angles in rad, "-" for pure numbers).
UNITS: dict[str, str] = _units()

__all__ = [
    "ETA",
    "NU",
    "DOF",
    "TAU",
    "TAUC",
    "DELTA",
    "ETA_D",
    "ETA_D_DOT",
    "ETA_D_DDOT",
    "ACTUATORS",
    "COMMANDS",
    "OUTPUTS",
    "RATES",
    "HEALTH",
    "DELTA_SIGNAL",
    "MAIN_THRUST",
    "UNITS",
]
