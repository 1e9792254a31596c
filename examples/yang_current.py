"""examples/bluerov2_current.py's current observer and integral action on the paper's vehicle (Section 4)
in a constant current it does not know (examples/unknown_current's model: Eq. (1)-(2) with
eta_dot = R(psi) nu + (V_cx, V_cy, 0), nu the velocity through the water), for Section 4's campaign
(scenarios/campaign-section4.toml). The laws are built by bluerov2_current.current_laws for this
model: the same virtual controls, observer and Lyapunov functions, the forces re-derived for this
M, C and D; and bounded_observer, the observer whose position demand -k1 p / sqrt(1 + |p|^2/ell^2)
asks at most k1 ell of ground speed (V1's position part ell^2 (sqrt(1 + |p|^2/ell^2) - 1), its
V-dot term -k1 |p|^2 / (1 + |p|^2/ell^2)): Section 4's far starts (up to 100 m) under noise and
10 Hz control ask the unbounded observer for 30 m/s and diverge. It derives in minutes on this
vehicle; on the BlueROV2's quadratic damping the sqrt terms kept canonical() busy past 50 minutes.

    python -m derivations.derive --spec examples/yang_current.py --out build/yang_current
"""
from bluerov2_current import current_laws
from unknown_current import MODEL

from derivations.spec import Spec
from specs.yang import DEFAULTS

SPEC = Spec(name="yang_current", model=MODEL, laws=current_laws(MODEL, speed_bound=True), c_prefix="yang_current_",
            description="The paper's vehicle in a current it does not know, with the current observer and integral "
                        "action of examples/bluerov2_current.py (examples/yang_current.py).",
            defaults=str(DEFAULTS))
