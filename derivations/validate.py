"""Checks a spec before anything is derived: every failure is a SpecError that names the law or
field and says what is allowed (derive exits 2 on it and writes nothing)."""
import re

import sympy as sp

from . import reserved, units
from .algebra import canonical, negative_sum_of_squares, undecided_minors
from .spec import EXPLICIT, SpecError, Wrap

_ALLOWED = ("+ - * /, integer powers, sqrt, rational powers b**sp.Rational(p, q) of a base shown positive, sin, cos, "
            "tanh, log of an argument shown positive (log(1 + x)), Abs and exact numbers")
_IDENT = re.compile(r"^[a-z][a-z0-9_]*$")


def _check_expression(where, expr, allowed_symbols, wrap=False):
    """Only what derivations.algebra decides exactly, and only declared symbols."""
    if isinstance(expr, sp.MatrixBase):
        for entry in expr:
            _check_expression(where, entry, allowed_symbols, wrap)
        return
    for node in sp.preorder_traversal(sp.sympify(expr)):
        if node.is_Symbol:
            if node not in allowed_symbols:
                same_name = [s for s in allowed_symbols if s.name == node.name]
                if same_name:
                    raise SpecError(f"{where}: symbol {node.name} is used with other assumptions than it was "
                                    f"declared with ({same_name[0].assumptions0} vs {node.assumptions0})")
                raise SpecError(f"{where}: symbol {node.name} is used but not declared here; allowed: "
                                f"{', '.join(sorted(s.name for s in allowed_symbols))}")
        elif node.is_Float:
            raise SpecError(f"{where}: {node} is a float; write exact numbers (sp.Rational('{node}'))")
        elif node.is_Number or node in (sp.pi, sp.E):
            continue
        elif node.is_Add or node.is_Mul:
            continue
        elif node.is_Pow:
            _check_power(where, node)
        elif node.func is sp.log:
            _check_shown_positive(where, node.args[0], f"log({sp.sstr(node.args[0])})", "argument",
                                  "log(b) is decided for b > 0 only: write log(1 + x) with x > -1 shown by the signs")
        elif node.func in (sp.sin, sp.cos, sp.tanh, sp.Abs) or (wrap and node.func is Wrap):
            continue
        else:
            raise SpecError(f"{where}: {node.func.__name__} is not handled by the exact decision procedure "
                            f"(derivations.algebra); allowed: {_ALLOWED}" + (", Wrap" if wrap else ""))


def _check_power(where, node):
    """Integer powers and sqrt of anything; b**(p/q) when b is shown positive (z3 proves b > 0 at every
    state: its real root is then defined and derivations.algebra.SMOOTH_FACTS hold); nothing else."""
    if node.exp.is_Integer or node.exp == sp.Rational(1, 2):
        return
    if not node.exp.is_Rational:
        raise SpecError(f"{where}: power {sp.sstr(node)}: the exponent {sp.sstr(node.exp)} is not supported "
                        "by the exact decision procedure; write an integer exponent, sp.sqrt(b), or a rational "
                        "exponent b**sp.Rational(p, q) of a base b shown positive")
    _check_shown_positive(where, node.base, f"power {sp.sstr(node)}", "base",
                          f"a rational power b**sp.Rational(p, q) is decided for b > 0 only (here the exponent is "
                          f"{node.exp}); write it of a positive base, e.g. (1 + x**2)**sp.Rational(p, q)")


POSITIVITY_TIMEOUT = 10.0   # s, per z3 decision that a base, an argument or a weight is positive


def _witness_text(decision):
    if decision.verdict == "sat":
        return "z3 finds it <= 0 at " + ", ".join(f"{k} = {mpmath_short(v)}" for k, v in decision.witness.items())
    if decision.verdict == "unknown":
        return f"z3 did not decide it ({decision.reason or 'unknown'})"
    return ""


def mpmath_short(text):
    return f"{float(text):.6g}"


def _check_shown_positive(where, expr, what, role, hint):
    if getattr(expr, "is_positive", None):
        return
    from .certify_smt import positivity
    d = positivity(sp.sympify(expr), POSITIVITY_TIMEOUT)
    if d.verdict != "unsat":
        raise SpecError(f"{where}: {what}: the {role} {sp.sstr(expr)} is not shown positive ({_witness_text(d)}); "
                        f"{hint}")


def _check_target(w, target):
    """-sum c_i w_i**2 with each c_i a product of positive symbols (as before), or else a weight
    function that z3 proves positive at every state (1/(1 + e**2), sqrt(1 + e**2), 1 - tanh(x)**2)."""
    from .certify_smt import decided_sum_of_squares
    if negative_sum_of_squares(target) is not None:
        return
    terms, left = decided_sum_of_squares(target, POSITIVITY_TIMEOUT)
    if terms is None:
        raise SpecError(f"{w}: target {sp.sstr(target)} is not a negative sum of squares; allowed: a form "
                        "that expands to -sum c_i*w_i**2, each c_i a product of positive or non-negative symbols, "
                        "positive numbers and absolute values "
                        "or a weight shown positive (1/(1 + e**2), sqrt(1 + e**2), 1 - tanh(x)**2)")
    for c, d in left:
        square = dict(terms)[c]
        raise SpecError(f"{w}: target {sp.sstr(target)} is not a negative sum of squares: the weight {sp.sstr(c)} of "
                        f"({sp.sstr(square)})**2 could not "
                        f"be shown positive ({_witness_text(d)}); allowed: -sum c_i*w_i**2 with every c_i > 0 at "
                        "every state")


def _declare(table, decl, where):
    name = decl.symbol.name
    if name in table:
        raise SpecError(f"{where}: symbol {name} is declared twice (also in {table[name]}); "
                        "each name is declared once")
    table[name] = where


def _shape(where, m, rows, cols=1):
    if m is None or not isinstance(m, sp.MatrixBase) or m.shape != (rows, cols):
        got = None if m is None or not isinstance(m, sp.MatrixBase) else m.shape
        raise SpecError(f"{where}: must be a {rows}x{cols} Matrix (got {got})")


def _mass_constraints(model, defaults):
    """M symmetric and positive definite by Sylvester's criterion: each leading principal minor
    provably positive, else positive at the default parameters and recorded as a constraint."""
    mass = sp.Matrix(model.mass)
    if any(canonical(c) != 0 for c in mass - mass.T):
        raise SpecError("model.mass: must be symmetric")
    values = {s: sp.Rational(defaults[s.name]) for s in model.p if s.name in defaults}
    constraints = []
    for i, minor in undecided_minors(mass):
        at = minor.xreplace(values)
        if minor.is_nonpositive or (at.is_number and not at > 0):
            raise SpecError(f"model.mass: not positive definite: the leading principal minor {i}, "
                            f"{sp.sstr(minor)}, is not > 0" + (f" (it is {at} at the defaults)" if at.is_number else "")
                            + "; a mass matrix must be symmetric positive definite")
        constraints.append(f"{sp.sstr(minor)} > 0")
    return constraints


def validate(spec, defaults):
    """All checks; returns the model constraints that are not provable by sign (for the manifest)."""
    model = spec.model
    if not re.match(r"^[A-Za-z][A-Za-z0-9_]*_$", spec.c_prefix or ""):
        raise SpecError(f"spec.c_prefix: {spec.c_prefix!r} is not a C identifier prefix: a letter, then letters, "
                        "digits or '_', ending in '_' (e.g. 'auvpolar_'); every C symbol starts with it")
    n = len(model.velocities)
    if len(model.pose) < 1:
        raise SpecError("model.pose: at least one State (a position), got none")
    if n < 1:
        raise SpecError("model.velocities: at least one State (a body velocity), got none")
    if len(model.forces) != n:
        raise SpecError(f"model.forces: one force per velocity ({n}), got {len(model.forces)}")
    table = {}
    for field_name in ("pose", "velocities", "forces", "parameters"):
        for d in getattr(model, field_name):
            _declare(table, d, f"model.{field_name}")
    derivation_names = ({z.name for z in model.z} | {f"delta_{v.name}" for v in model.nu}
                        | {a.name for a in model.nu_dot})
    for name in sorted(derivation_names & set(table)):
        raise SpecError(f"model: the name {name} is reserved for the derivation (z_<velocity>, delta_<velocity>, "
                        "<velocity>_dot)")
    s, p, nu = set(model.s), set(model.p), set(model.nu)
    _shape("model.kinematics", model.kinematics, len(model.pose))
    _check_expression("model.kinematics", model.kinematics, s | p)
    _shape("model.mass", model.mass, n, n)
    _check_expression("model.mass", model.mass, p)
    for name in ("coriolis", "damping"):
        _shape(f"model.{name}", getattr(model, name), n)
        _check_expression(f"model.{name}", getattr(model, name), nu | p)
    constraints = _mass_constraints(model, defaults)

    names = [law.name for law in spec.laws]
    if not spec.laws or len(set(names)) != len(names):
        raise SpecError(f"spec.laws: at least one law, each name once (got {names})")
    for law in spec.laws:
        _validate_law(law, model, table, n)
    reserved.check(spec)      # names that clash with the runtime's keys or the generated code's
    units.check(spec)         # issue 22: every expression dimensionally, from the declared units
    return constraints


def _validate_law(law, model, model_table, n):
    w = f"law {law.name}"
    if not _IDENT.match(law.name):
        raise SpecError(f"{w}: name must be lower case letters, digits and underscores")
    table = dict(model_table)
    chart_syms = set(law.chart.symbols)
    for d in law.chart.coordinates:
        if d.symbol in set(model.s):
            continue            # a state used as its own coordinate (x in a Cartesian chart)
        _declare(table, d, f"{w}: chart")
    for field_name in ("gains", "inputs"):
        for d in getattr(law, field_name):
            _declare(table, d, f"{w}: {field_name}")
    q = set(law.coordinates)
    if not q <= chart_syms or not q:
        raise SpecError(f"{w}: coordinates must be among the chart {law.chart.name}'s "
                        f"({', '.join(c.name for c in law.chart.symbols)})")
    if law.chart.polar and len(model.pose) != 3:
        raise SpecError(f"{w}: the polar chart needs a pose (x, y, psi) of three states")
    k, extra, p, z = set(law.k), set(law.input_symbols), set(model.p), set(model.z)
    xc = _validate_states(w, law, model, table)
    if law.chart.of_state is not None:
        for c, expr in law.chart.of_state.items():
            _check_expression(f"{w}: chart {law.chart.name}, coordinate {c}", expr, set(model.s) | extra, wrap=True)
    if law.kind == EXPLICIT:
        _validate_explicit(w, law, model, q | set(model.nu) | z | xc | k | p | extra, n)
    else:
        _validate_backstepping(w, law, q, k | p | extra | xc, z, n)
    _check_demand_bounds(w, law, model)
    if not set(law.singular) <= q:
        raise SpecError(f"{w}: singular must name coordinates of the law")
    if not law.singular and not law.target_point:
        raise SpecError(f"{w}: a law without a singularity states its target_point ({{coordinate: value}})")


def _validate_backstepping(w, law, q, known, z, n):
    for name in ("alpha", "lyapunov_kinematic", "error_dynamics", "target"):
        if getattr(law, name) is None:
            raise SpecError(f"{w}: a backstepping law gives {name} (or give tau for an explicit law)")
    if law.lyapunov is not None:
        raise SpecError(f"{w}: lyapunov is the whole V of an explicit law; a backstepping law's V is "
                        "lyapunov_kinematic + z^T W M z / 2")
    _shape(f"{w}: alpha", law.alpha, n)
    _check_expression(f"{w}: alpha", law.alpha, q | known, wrap=True)
    _check_expression(f"{w}: lyapunov_kinematic", law.lyapunov_kinematic, q | known, wrap=True)
    _shape(f"{w}: error_dynamics", law.error_dynamics, n)
    _check_expression(f"{w}: error_dynamics", law.error_dynamics, q | z | known, wrap=True)
    _check_expression(f"{w}: target", law.target, q | z | known, wrap=True)
    if law.z_weight is not None:
        _shape(f"{w}: z_weight", law.z_weight, n, n)
        _check_expression(f"{w}: z_weight", law.z_weight, known)
    _check_target(w, law.target)


def _validate_explicit(w, law, model, allowed, n):
    """tau given: no virtual controls, error dynamics, z weight or correction; a target only with V."""
    if law.error_dynamics is not None or law.z_weight is not None or law.solve_correction:
        raise SpecError(f"{w}: an explicit law (tau given) has no error_dynamics, z_weight or solve_correction; "
                        "those belong to a backstepping law")
    if any(a != 0 for a in law.alpha):
        raise SpecError(f"{w}: an explicit law (tau given) has no virtual controls alpha")
    _shape(f"{w}: tau", law.tau, n)
    _check_expression(f"{w}: tau", law.tau, allowed)
    if (law.lyapunov is None) != (law.target is None):
        raise SpecError(f"{w}: an explicit law gives lyapunov and target together (V and the form V_dot must take), "
                        "or neither")
    if law.lyapunov is not None:
        _check_expression(f"{w}: lyapunov", law.lyapunov, allowed)
        _check_expression(f"{w}: target", law.target, allowed)
        _check_target(w, law.target)


def _validate_states(w, law, model, table):
    """Controller states: declared once with a decimal initial value, one dynamics row each, in what
    the controller measures; estimates map unknown parameters to expressions of them."""
    from .spec import ControllerState
    for d in law.states:
        if not isinstance(d, ControllerState):
            raise SpecError(f"{w}: states: {d!r} is not a ControllerState(symbol, unit, description, initial=...)")
        _declare(table, d, f"{w}: states")
        if d.initial in {p.name for p in model.pose}:
            continue
        try:
            sp.Rational(d.initial)
        except (TypeError, ValueError, sp.SympifyError):
            raise SpecError(f"{w}: states: {d.name}: initial {d.initial!r} is not a decimal string "
                            f"(e.g. \"0\") or a pose coordinate ({', '.join(p.name for p in model.pose)})") from None
    xc = set(law.xc)
    if not law.states:
        if law.state_dynamics is not None and len(law.state_dynamics):
            raise SpecError(f"{w}: state_dynamics given without states: declare each controller state")
    else:
        _shape(f"{w}: state_dynamics", law.state_dynamics, len(law.states))
        measured = (set(law.chart.symbols) | set(model.nu) | set(model.z) | xc | set(model.p) | set(law.k)
                    | set(law.input_symbols))
        _check_expression(f"{w}: state_dynamics", law.state_dynamics, measured)
    unknowns = set(model.unknowns)
    for key, value in (law.estimates or {}).items():
        if key not in unknowns:
            raise SpecError(f"{w}: estimates: {key} is not an unknown parameter of the model (Param(..., known=False));"
                            f" unknown: {', '.join(s.name for s in model.unknowns) or 'none'}")
        _check_expression(f"{w}: estimates[{key}]", value, xc | set(model.known_p) | set(law.k))
    return xc


def _check_demand_bounds(w, law, model):
    """DemandBounds: keys among the model's velocities (alpha, states) and forces (tau), each bound a
    decimal string of a number > 0, at least one bound."""
    from .spec import DemandBounds
    b = law.demand_bounds
    if b is None:
        return
    if not isinstance(b, DemandBounds):
        raise SpecError(f"{w}: demand_bounds must be a DemandBounds(alpha=..., tau=..., states=...), "
                        f"got {type(b).__name__}")
    allowed = {"alpha": set(model.nu), "tau": set(model.tau), "states": set(model.nu)}
    for field_name, keys in allowed.items():
        table = getattr(b, field_name) or {}
        if not isinstance(table, dict):
            raise SpecError(f"{w}: demand_bounds.{field_name} must be a dict {{symbol: \"bound\"}}")
        for key, value in table.items():
            if key not in keys:
                raise SpecError(f"{w}: demand_bounds.{field_name}: {key} is not one of "
                                f"{', '.join(s.name for s in sorted(keys, key=str))}")
            try:
                number = sp.Rational(value) if isinstance(value, str) else None
            except (TypeError, ValueError, sp.SympifyError):
                number = None
            if number is None or not number > 0:
                raise SpecError(f"{w}: demand_bounds.{field_name}[{key}]: {value!r} is not a decimal string of a "
                                "number > 0 (e.g. \"2.5\")")
    if not (b.alpha or b.tau):
        raise SpecError(f"{w}: demand_bounds: give at least one bound (alpha or tau)")


def check_defaults(spec, params, gains):
    """Every parameter and gain has a default (declared, or in the defaults TOML): the runtime
    starts every run from them, and a --set cannot stand in for one that is missing."""
    where = f" in {spec.defaults}" if spec.defaults else ""
    for d in spec.model.parameters:
        if d.name not in params:
            raise SpecError(f"model.parameters: {d.name} has no default; give one (Param(..., default=\"...\")) "
                            f"or in [params]{where} of the spec's defaults TOML")
    for law in spec.laws:
        for g in law.gains:
            if g.name not in gains:
                raise SpecError(f"law {law.name}: gains: {g.name} has no default; give one "
                                f"(Gain(..., default=\"...\")) or in [gains]{where} of the spec's defaults TOML")
