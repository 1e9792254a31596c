"""The public spec API: a user's vehicle model and control laws, in plain Python and SymPy.

A spec file is a Python module that defines `SPEC = Spec(...)`; everything else (the proof
obligations, the CasADi functions, the manifest spec.json) is derived from it by

    python -m derivations.derive --spec FILE --out DIR

Rules a spec follows (checked by derivations.validate, each break is a SpecError naming the field):
- every symbol is declared once, as a State, Param, Gain, Input or chart coordinate, with its unit;
  its sign constraint is the SymPy assumption it was made with (positive=True is "> 0");
- the dynamics are M nu_dot + coriolis(nu) + damping(nu) = tau, M symmetric positive definite,
  coriolis and damping given as force vectors (C(nu) nu and D(nu) nu); |u| is written sp.Abs(u);
- expressions use + - * /, integer powers, sqrt, sin, cos and Abs, and tanh, rational powers and log
  of a base shown positive (what derivations.algebra decides exactly); a chart, and a backstepping
  law's alpha, V1, error dynamics and target, may also use Wrap (an angle error, such as the error
  to a heading reference that is a controller state);
- a law's target is a negative sum of squares, -sum c_i w_i**2, each c_i a product of positive
  symbols and positive numbers.
"""
import importlib.util
import os
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import sympy as sp


class SpecError(Exception):
    """A spec that cannot be used; the message names the law or field and what is allowed."""


def wrap_value(a: Any) -> Any:
    """wrap(a) to (-pi, pi] of a number (mpmath's, numpy's or a float): a - 2 pi ceil((a - pi) / (2 pi)),
    the rule the generated code uses (to_casadi.wrap_angle), for lambdify's numeric checks."""
    import mpmath  # type: ignore[import-untyped]
    if isinstance(a, (mpmath.mpf, mpmath.mpc)):
        return a - 2 * mpmath.pi * mpmath.ceil((a - mpmath.pi) / (2 * mpmath.pi))
    import numpy as np
    return a - 2 * np.pi * np.ceil((a - np.pi) / (2 * np.pi))


class Wrap(sp.Function):
    """wrap(a) to (-pi, pi]: an angle error. Its derivative is 1 wherever it is smooth."""
    is_real = True
    _imp_ = staticmethod(wrap_value)      # what lambdify evaluates it with

    @classmethod
    def eval(cls, a: sp.Expr) -> sp.Expr | None:
        # a number's wrap, exactly (Wrap(0) = 0 at the target point); a symbolic argument stays unevaluated
        if a.is_number and a.is_real:
            return a - 2 * sp.pi * sp.ceiling((a - sp.pi) / (2 * sp.pi))
        return None

    def fdiff(self, argindex: int = 1) -> sp.Expr:
        return sp.Integer(1)


@dataclass(frozen=True)
class Declared:
    """A declared symbol with its unit. The sign constraint is the symbol's SymPy assumption."""
    symbol: sp.Symbol
    unit: str = ""
    description: str = ""
    default: str | None = None   # a decimal string; a value in the spec's defaults TOML takes precedence

    @property
    def name(self) -> str:
        return self.symbol.name

    @property
    def constraint(self) -> str:
        if self.symbol.is_positive:
            return "> 0"
        if self.symbol.is_nonnegative:
            return ">= 0"
        return "real"


class State(Declared):
    """A component of the state s (a pose coordinate or a body velocity)."""


@dataclass(frozen=True)
class Param(Declared):
    """A model parameter: an entry of the parameter vector p (a mass, a damping, a current).
    known=False makes it an unknown constant of the water or the plant (a current, a damping error):
    the plant runs at its true value, no law's forces or controller-state dynamics may read it
    (obligation known-only-<law>), alpha-dot is taken along the kinematics at the controller's belief
    of it (0, or the law's estimate of it), and V-dot along the true closed loop keeps it a symbol."""
    known: bool = True


class Gain(Declared):
    """A law's gain or weight: an entry of the law's gain vector k."""


@dataclass(frozen=True)
class Input(Declared):
    """A force input of the model (tau), or an extra scalar input of a law (a desired heading).
    A law's input may carry a bound: the C refuses |value| > bound (bound_single in the float
    build), e.g. an angle whose error psi - psi_d would lose its digits beyond it."""
    bound: str | None = None   # a decimal string, or None: any finite value
    bound_single: str | None = None  # the float build's bound; None: the same as bound


@dataclass(frozen=True)
class ControllerState(Declared):
    """A state of a law's controller (an integral of the position error, an estimate of a current):
    the controller's memory, integrated with the plant and held between the samples of a sampled
    controller. `initial` is its value at the start of every run: a decimal string, or the name of a
    pose coordinate ("x"), whose measured start it then takes (an observer that starts where the
    vehicle is)."""
    initial: str = "0"


class Coordinate(Declared):
    """A coordinate of a chart (e, theta, phi; or an angle error defined from the state)."""


def _immutable(m: Any) -> sp.ImmutableMatrix | None:
    return None if m is None else sp.ImmutableMatrix(m)


@dataclass(frozen=True, eq=False)
class Model:
    """The vehicle: kinematics pose_dot(pose, nu) and M nu_dot + coriolis + damping = tau."""
    name: str
    pose: tuple[State, ...]        # (x, y, psi)
    velocities: tuple[State, ...]  # the body velocities nu
    forces: tuple[Input, ...]      # tau, in the order of the rows of the dynamics
    parameters: tuple[Param, ...]  # the parameter vector p, in this order
    kinematics: sp.MatrixBase      # pose_dot in (pose, nu, parameters)
    mass: sp.MatrixBase            # M, symmetric positive definite
    coriolis: sp.MatrixBase        # the Coriolis force vector C(nu) nu
    damping: sp.MatrixBase         # the damping force vector D(nu) nu
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("kinematics", "mass", "coriolis", "damping"):
            object.__setattr__(self, name, _immutable(getattr(self, name)))

    @property
    def states(self) -> tuple[State, ...]:
        return tuple(self.pose) + tuple(self.velocities)

    @property
    def s(self) -> tuple[sp.Symbol, ...]:
        return tuple(d.symbol for d in self.states)

    @property
    def nu(self) -> tuple[sp.Symbol, ...]:
        return tuple(d.symbol for d in self.velocities)

    @property
    def tau(self) -> tuple[sp.Symbol, ...]:
        return tuple(d.symbol for d in self.forces)

    @property
    def p(self) -> tuple[sp.Symbol, ...]:
        return tuple(d.symbol for d in self.parameters)

    @property
    def unknowns(self) -> tuple[sp.Symbol, ...]:
        """The parameters the controller does not know (Param(..., known=False)), in p's order."""
        return tuple(d.symbol for d in self.parameters if not d.known)

    @property
    def known_p(self) -> tuple[sp.Symbol, ...]:
        return tuple(d.symbol for d in self.parameters if d.known)

    @property
    def z(self) -> tuple[sp.Symbol, ...]:
        """The backstepping errors z = nu - alpha, one per velocity: z_u, z_v, z_r."""
        return tuple(sp.Symbol(f"z_{n.name}", real=True) for n in self.nu)

    @property
    def nu_dot(self) -> tuple[sp.Symbol, ...]:
        return tuple(sp.Symbol(f"{n.name}_dot", real=True) for n in self.nu)

    def tau_of(self, nu_dot: Sequence[sp.Expr]) -> sp.Matrix:
        """The dynamics solved for tau: M nu_dot + coriolis + damping."""
        return sp.Matrix(self.mass) * sp.Matrix(nu_dot) + sp.Matrix(self.coriolis) + sp.Matrix(self.damping)

    def accelerations(self, tau: Sequence[sp.Expr]) -> sp.Matrix:
        """The dynamics solved for nu_dot given tau."""
        nd = self.nu_dot
        eqs = self.tau_of(nd) - sp.Matrix(tau)
        sol = sp.solve(list(eqs), list(nd), dict=True)[0]
        return sp.Matrix([sol[a] for a in nd])

    def plant(self, tau: Sequence[sp.Expr] | None = None) -> sp.Matrix:
        """s_dot = f(s, tau): the kinematics stacked on the dynamics."""
        return sp.Matrix(self.kinematics).col_join(self.accelerations(self.tau if tau is None else tau))


@dataclass(frozen=True, eq=False)
class Chart:
    """Coordinates a law is written in. `of_state` maps each coordinate to an expression of the
    state (and of the law's inputs); the polar chart is built in (see polar_chart)."""
    name: str
    coordinates: tuple[Coordinate, ...]
    of_state: dict[sp.Symbol, sp.Expr] | None = None  # {coordinate: expression}; None for the built-in polar chart
    distance: sp.Symbol | None = None  # the coordinate that is 0 at the target where the chart is singular
    polar: bool = False

    @property
    def symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(c.symbol for c in self.coordinates)


def polar_chart() -> Chart:
    """x = -e cos(theta), y = -e sin(theta), phi = wrap(psi - theta) to (-pi, pi] (Eq. 3), for a
    model whose pose is (x, y, psi). Singular at e = 0, where theta and phi are undefined."""
    from . import polar
    return Chart("polar", (Coordinate(polar.e, "m", "distance to the target"),
                           Coordinate(polar.theta, "rad", "bearing of the vehicle seen from the target"),
                           Coordinate(polar.phi, "rad", "heading relative to the line of sight")),
                 None, distance=polar.e, polar=True)


def chart(name: str, coordinates: Mapping[Coordinate, sp.Expr | str | float]) -> Chart:
    """A chart from {Coordinate: expression of the state and the law's inputs}."""
    coords = tuple(coordinates)
    return Chart(name, coords, {c.symbol: sp.sympify(coordinates[c]) for c in coords})


@dataclass(frozen=True, eq=False)
class Condition:
    """A condition on a law's parameters and gains that the runtime checks and reports: it holds
    when every rate exceeds `than` (Theorem 2's cascade: z decays faster than e). derive writes
    the CasADi function <name>_<law>(p, k) -> (rates, than) and lists the condition in spec.json."""
    name: str                 # the function is <name>_<law>
    id: str                   # the condition's id in reports
    title: str                # the question it answers
    rates: tuple[tuple[str, sp.Expr], ...]  # (label, expression in p and k)
    than: tuple[str, sp.Expr]               # (label, expression in p and k)
    source: str = ""
    references: dict[str, str] | None = None  # {parameter or gain name: what the boundary is in it, "k4 = k1 m_v"}
    report: bool = True       # whether the report gives it a section (a sweep draws it either way)


@dataclass(frozen=True, eq=False)
class DemandBounds:
    """What a law may demand over a stated set of states (issue 22 item 5): |alpha_i| <= alpha[v_i] and
    |tau_j| <= tau[tau_j] at every state whose velocities lie in |v| <= states[v] (anywhere in
    position; e > 0 for a polar law). Bounds are decimal strings; each dict may name some components
    only. Decided by z3 at the scenario's parameters and gains: the obligation demand-bounded-<law>."""
    alpha: dict[sp.Symbol, str] | None = None   # {velocity symbol: bound on |alpha| of that velocity}
    tau: dict[sp.Symbol, str] | None = None     # {force symbol: bound on |tau| of that force}
    states: dict[sp.Symbol, str] | None = None  # {velocity symbol: bound on |velocity|}: the set of states


BACKSTEPPING = "backstepping"
EXPLICIT = "explicit"
LAW_KINDS = (BACKSTEPPING, EXPLICIT)


@dataclass(frozen=True, eq=False)
class Law:
    """A control law of one of two kinds (`kind`):
    - backstepping: virtual controls alpha(q, x_c), V = V1(q, x_c) + z^T W M z / 2, chosen M z_dot,
      and the form V_dot must take; tau is derived;
    - explicit (tau given): tau as an expression in what the controller knows, with an optional
      Lyapunov candidate `lyapunov` (the whole V) and, with it, the target V_dot must meet.
    Either kind may declare controller states x_c (`states`, their dynamics `state_dynamics` in what
    the controller measures: q, nu, z, x_c, the known parameters, gains and inputs) and estimates of
    unknown parameters ({unknown Param symbol: expression of x_c}), which the controller's model uses
    in place of the unknown's nominal 0."""
    name: str                 # the law's id: lower case letters, digits, underscores
    source: str               # where the law comes from (paper, equation)
    chart: Chart
    coordinates: tuple[sp.Symbol, ...]  # q: the chart coordinates the law uses
    alpha: sp.MatrixBase | None = None      # backstepping: virtual body velocities alpha(q, x_c)
    lyapunov_kinematic: sp.Expr | None = None  # backstepping: V1(q, x_c, unknowns)
    error_dynamics: sp.MatrixBase | None = None  # backstepping: chosen M z_dot in (q, z, x_c), before a correction
    target: sp.Expr | None = None  # the form V_dot must take: -sum c_i w_i**2 (explicit: only with a lyapunov)
    gains: tuple[Gain, ...] = ()   # the gain vector k, in this order
    inputs: tuple[Input, ...] = ()  # extra scalar inputs (a desired heading)
    z_weight: sp.MatrixBase | None = None  # W in V = V1 + z^T W M z / 2; None is the identity
    solve_correction: bool = False  # derive extra M z_dot terms that cancel V_dot's cross terms
    singular: tuple[sp.Symbol, ...] = ()  # coordinates at whose 0 the law is undefined (e: e = 0)
    target_point: dict[sp.Symbol, sp.Expr] | None = None  # the target in q, for a law without a singularity
    #                                                    ({x: 0, ...})
    description: str = ""
    conditions: tuple[Condition, ...] = ()  # what the runtime checks of p and k beyond the signs
    unit_weights: tuple[str, ...] = ()  # units of implicit weights 1 by which V1, M z_dot and the target
    #                                    add unlike units (derivations/units.py)
    demand_bounds: DemandBounds | None = None  # bounds on alpha and tau over a set of states, decided by z3
    states: tuple[ControllerState, ...] = ()  # x_c: the controller's own states, in this order
    state_dynamics: sp.MatrixBase | None = None  # x_c_dot, one row per controller state
    estimates: dict[sp.Symbol, sp.Expr] | None = None  # {unknown parameter: its estimate, in x_c}
    tau: sp.MatrixBase | None = None        # explicit: the forces, in (q, nu, x_c, known p, k, inputs)
    lyapunov: sp.Expr | None = None         # explicit: the Lyapunov candidate V(q, nu, x_c, unknowns)

    def __post_init__(self) -> None:
        for name in ("alpha", "error_dynamics", "z_weight", "state_dynamics", "tau"):
            object.__setattr__(self, name, _immutable(getattr(self, name)))
        object.__setattr__(self, "coordinates", tuple(self.coordinates))
        object.__setattr__(self, "states", tuple(self.states))
        if self.tau is not None and self.alpha is None:
            # an explicit law has no virtual controls: z = nu - 0, so every later stage that writes
            # V-dot or the Lyapunov function in z reads it in nu
            object.__setattr__(self, "alpha", sp.ImmutableMatrix.zeros(self.tau.rows, 1))
            if self.lyapunov_kinematic is None:
                object.__setattr__(self, "lyapunov_kinematic", sp.Integer(0))

    @property
    def kind(self) -> str:
        return EXPLICIT if self.tau is not None else BACKSTEPPING

    @property
    def k(self) -> tuple[sp.Symbol, ...]:
        return tuple(g.symbol for g in self.gains)

    @property
    def input_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(i.symbol for i in self.inputs)

    @property
    def xc(self) -> tuple[sp.Symbol, ...]:
        """The controller states' symbols, in declared order."""
        return tuple(d.symbol for d in self.states)

    @property
    def xc_dot(self) -> sp.ImmutableMatrix:
        """x_c_dot as declared (an empty column for a law without controller states)."""
        return self.state_dynamics if self.state_dynamics is not None else sp.ImmutableMatrix.zeros(0, 1)

    @property
    def polar(self) -> bool:
        """Singular at the target: evaluated only at a distance (the runtime's e_min)."""
        return bool(self.singular)


@dataclass(frozen=True, eq=False)
class Spec:
    """A model, its laws, the C prefix and where the default values come from."""
    name: str
    model: Model
    laws: tuple[Law, ...]
    c_prefix: str
    description: str = ""     # the report's opening paragraph
    defaults: str | None = None  # a scenario TOML whose [params] and [gains] hold the defaults, relative to the spec
    # (ctx: pipeline.Context) -> list of obligations.Obligation, run before the generic ones (Any: both
    # modules import this one, and derivations/ keeps its imports free of circles)
    extra_obligations: Callable[[Any], list[Any]] | None = None
    claims: tuple[dict[str, str], ...] = ()  # what a run shows: {"text": ..., "limit": a state, "tau", "V_dot"
    #                                          or "arrival"}
    required_obligations: tuple[str, ...] = ()  # ids `auvpolar verify` insists on; empty: every obligation of the laws
    path: str = ""            # set by load_spec: the spec file, as given

    def law(self, name: str) -> Law:
        for law in self.laws:
            if law.name == name:
                return law
        raise KeyError(name)


def _sibling_names(folder: Path) -> set[str]:
    """The top-level module names a file or package in `folder` provides (not the standard
    library's: a sibling random.py would not shadow it for the rest of the process)."""
    names = {p.stem for p in folder.glob("*.py")}
    names |= {p.name for p in folder.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    return names - set(sys.stdlib_module_names) - set(sys.builtin_module_names) - {"__init__"}


@contextmanager
def _siblings_importable(folder: Path) -> Iterator[None]:
    """The spec's folder first on the import path while it loads, so `import helpers` finds its
    sibling helpers.py; afterwards the path and sys.modules are as before: a sibling module is not
    left for the next spec (whose folder may hold another helpers.py), nor is one loaded earlier used."""
    names = _sibling_names(folder)
    saved = {n: m for n, m in sys.modules.items() if n.split(".")[0] in names}
    for n in saved:
        del sys.modules[n]
    sys.path.insert(0, str(folder))
    try:
        yield
    finally:
        sys.path.remove(str(folder))
        for n in [n for n in sys.modules if n.split(".")[0] in names]:
            del sys.modules[n]
        sys.modules.update(saved)


def load_spec(path: str | os.PathLike[str]) -> Spec:
    """Import a spec file and return its SPEC; a file that cannot be imported is a SpecError."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"--spec {path}: no such file (a spec is a Python file that defines SPEC)")
    if path.suffix != ".py":
        raise SpecError(f"--spec {path}: not a .py file (a spec is a Python file that defines SPEC)")
    mod_name = f"_auvpolar_spec_{path.stem}"
    loader = importlib.util.spec_from_file_location(mod_name, path)
    if loader is None or loader.loader is None:   # not for a .py file that exists; named, not an AttributeError
        raise SpecError(f"--spec {path}: Python finds no loader for it (a spec is a Python file that defines SPEC)")
    module = importlib.util.module_from_spec(loader)
    sys.modules[mod_name] = module
    try:
        with _siblings_importable(path.resolve().parent):
            loader.loader.exec_module(module)
    except SystemExit as exc:  # would end derive with the spec's status and no word
        del sys.modules[mod_name]
        raise SpecError(f"--spec {path}: called sys.exit({exc.code!r}) while being imported; a spec defines "
                        "SPEC and returns") from None
    except Exception as exc:   # any error in the user's file: report it, do not trace into derive
        del sys.modules[mod_name]
        raise SpecError(f"--spec {path}: cannot be imported: {type(exc).__name__}: {exc}") from exc
    spec = getattr(module, "SPEC", None)
    if not isinstance(spec, Spec):
        raise SpecError(f"--spec {path}: defines no SPEC = Spec(...) (found {type(spec).__name__})")
    object.__setattr__(spec, "path", path.as_posix())
    return spec
