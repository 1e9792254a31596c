"""The generated CasADi functions as module attributes: `import auvpolar.generated as g`.

    g.to_polar(s) -> (e, theta, phi)          g.plant(s, tau, p) -> s_dot
    g.tau_paper(xi, p, k), g.tau_corrected(xi, p, k), g.tau_cartesian(s, p, k, psi_d) -> tau
    g.closed_loop_<law>(s, p, k[, psi_d]) -> s_dot
    g.rk4_step_<law>(s, p, k[, psi_d], dt) -> s_next
    g.jac_closed_loop_<law>(s, p, k[, psi_d]) -> J (6x6)
    g.lyapunov_<law>(s, p, k[, psi_d]) -> (V, V_dot)

The polar laws (paper, corrected) divide by e: never call them at the target.
"""
import casadi

from .paths import generated_dir

LAWS = ("paper", "corrected", "cartesian")
POLAR_LAWS = ("paper", "corrected")
_cache = {}


def names():
    return sorted(p.stem for p in (generated_dir() / "casadi").glob("*.casadi"))


def load(name):
    if name not in _cache:
        path = generated_dir() / "casadi" / f"{name}.casadi"
        if not path.is_file():
            raise AttributeError(f"no generated function {name!r} (have: {', '.join(names())})")
        _cache[name] = casadi.Function.load(str(path))
    return _cache[name]


def __getattr__(name):
    if name.startswith("_"):
        raise AttributeError(name)
    return load(name)
