"""A spec for tests/test_truth_kinematic_current.py: the without_integral law of
examples/integral_backstepping.py alone (no controller states, so derive writes its C library and
truth plant) on examples/unknown_current's model, whose kinematics carry a current the controller
does not know.

    python -m derivations.derive --spec tests/kinematic_current_spec.py --out build/kinematic_current
"""
import sys
from pathlib import Path

EXAMPLES = str(Path(__file__).resolve().parents[1] / "examples")
if EXAMPLES not in sys.path:
    sys.path.insert(0, EXAMPLES)

from integral_backstepping import NO_INTEGRAL  # noqa: E402
from unknown_current import MODEL  # noqa: E402

from derivations.spec import Spec  # noqa: E402
from specs.yang import DEFAULTS  # noqa: E402

SPEC = Spec(name="kinematic_current", model=MODEL, laws=(NO_INTEGRAL,), c_prefix="kincur_",
            description="The Cartesian baseline without integral action in a current the controller does not know "
                        "(tests/kinematic_current_spec.py).",
            defaults=str(DEFAULTS))
