"""examples/pid.py's PID / DP controller with back-calculation anti-windup on the BlueROV2 Heavy
(specs/bluerov2.py's model), the baseline a law for this vehicle is judged beside.

Gains by the same pole placement on the nominal mass (M_j = m + m_a per axis, d_j the linear
damping): a triple pole at -0.5 rad/s in surge and sway, at -1 rad/s in yaw. The controller
saturates at the truth plant's thrust box (specs/bluerov2.force_limits: 20 sqrt(2) N in surge and
sway, 5.34 sqrt(2) N m in yaw, as decimals rounded down), so its anti-windup acts where the
thrusters do.

    python -m derivations.derive --spec examples/pid_bluerov2.py --out build/pid_bluerov2
"""
import math

import sympy as sp
from pid import pid_law

from derivations.section4 import read_defaults
from derivations.spec import Spec
from specs.bluerov2 import DEFAULTS, MODEL, force_limits

PARAMS = {k: sp.Rational(v) for k, v in read_defaults(DEFAULTS)[0].items()}
# the box as decimals a little inside the exact one (a controller's limits are numbers it stores)
BOX = tuple(sp.Rational(math.floor(float(b) * 1000), 1000) for b in force_limits())
PID = pid_law(MODEL, [(PARAMS["m"] + PARAMS["m_au"], PARAMS["d_u"], sp.Rational(1, 2)),
                      (PARAMS["m"] + PARAMS["m_av"], PARAMS["d_v"], sp.Rational(1, 2)),
                      (PARAMS["I_z"] + PARAMS["m_ar"], PARAMS["d_r"], 1)], box=BOX)

SPEC = Spec(name="pid_bluerov2", model=MODEL, laws=(PID,), c_prefix="pid_bluerov2_",
            description="A PID / DP controller with back-calculation anti-windup on the BlueROV2 Heavy, as an "
                        "explicit law with controller states (examples/pid_bluerov2.py).",
            defaults=str(DEFAULTS))
