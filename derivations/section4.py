"""Section 4 of the paper: the reference scenario, as printed."""
import sympy as sp

PARAMS = {"m_u": "1.1274", "m_v": "1.8902", "m_r": "0.1278",
          "d_u": "0.0385", "d_v": "0.1183", "d_r": "0.0308"}
M_UV_PRINTED = "-0.7628"
E0, PHI0, THETA0 = "100", -sp.pi / 4, sp.pi / 3
NU0 = {"u": "3", "v": "1", "r": "2"}
GAINS = {"k1": "1", "k2": "1", "k3": "3", "k4": "2", "k5": "1"}


def initial_state():
    """s(0) from the printed polar values: x = -e cos(theta), y = -e sin(theta), psi = theta + phi."""
    e0 = sp.Rational(E0)
    return [-e0 * sp.cos(THETA0), -e0 * sp.sin(THETA0), THETA0 + PHI0,
            sp.Rational(NU0["u"]), sp.Rational(NU0["v"]), sp.Rational(NU0["r"])]
