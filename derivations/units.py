"""Dimensional analysis of a spec (issue 22, item 6): every expression is checked from the units
declared on its State, Param, Gain, Input and Coordinate symbols.

A unit string is a product of unit names with integer powers, with at most one '/':
"kg", "kg m^2", "kg/s", "kg m^2/s", "1/s", "rad/s", "N m", "1/m^2". The names are those of
sympy.physics.units (kg, m, s, N, J, rad, deg, ...), which gives their dimensions in SI.
Radians are dimensionless (rad/s adds to 1/s) but are kept in the units a message shows.
A symbol declared with the empty unit "" has no declared unit: a product or sum that contains it
has none either and is not compared with the unit it must have, while the sums inside it still
are (write "1" for a dimensionless gain or weight, to have it checked). A law none of whose gains
declares a unit is checked only for its sums and function arguments, not for the units its alpha,
M z_dot, V and target must have.

The rules, each a SpecError naming the law or field, the expression and the two units:
- a sum adds like units (1 + e, with e in m, is refused);
- the argument of sin, cos, exp, log, tanh, ... is dimensionless, and so is an exponent;
- the model: each row of the kinematics is its pose coordinate's unit per second; M nu_dot,
  the Coriolis and the damping force vectors are in the unit of each force (N, N m);
- a chart coordinate is in the unit of its defining expression;
- a law: each virtual control alpha_i is in the unit of its velocity; each row of the chosen
  error dynamics M z_dot is in the unit of its force; V1 and z^T W M z / 2 are in one unit, that
  of V, and the target is in the unit of V per second; a condition's rates are in one unit;
- a law's unit_weights (units of implicit weights equal to 1, e.g. the paper's 1 J/rad^2 that
  adds phi^2/2 to z^T M z/2) let V1, the error dynamics and the target add units that differ by
  products of integer powers of them, in those three fields only.
"""
import re
from dataclasses import dataclass

import sympy as sp
from sympy.physics import units as _u
from sympy.physics.units.systems.si import SI, dimsys_SI

from .spec import SpecError, Wrap

_SI_BASE = (_u.kg, _u.m, _u.s, _u.A, _u.K, _u.mol, _u.cd)
# the SI base dimensions' names ("mass", "length", ...) and the unit each is shown in
_SHOW = {str(SI.get_quantity_dimension(q).name): str(q.abbrev) for q in _SI_BASE}
_BASES = tuple(_SHOW)
_ANGLES = {"rad": sp.Integer(1), "radian": sp.Integer(1), "radians": sp.Integer(1)}
_FACTOR = re.compile(r"^([A-Za-z_]+)(?:\^(-?\d+))?$")


@dataclass(frozen=True)
class Unit:
    """Exponents of the SI base dimensions; rad is kept apart for the messages and ignored by ==."""
    dims: tuple          # of Rational, in the order of _BASES
    rad: object = 0      # the exponent of rad (an int or a SymPy Rational)

    def __mul__(self, other):
        return Unit(tuple(a + b for a, b in zip(self.dims, other.dims, strict=True)), self.rad + other.rad)

    def __pow__(self, exp):
        return Unit(tuple(a * exp for a in self.dims), self.rad * exp)

    def __truediv__(self, other):
        return self * other ** -1

    def __eq__(self, other):
        return isinstance(other, Unit) and self.dims == other.dims

    def __hash__(self):
        return hash(self.dims)

    @property
    def dimensionless(self):
        return all(d == 0 for d in self.dims)

    def __str__(self):
        pairs = [(_SHOW[b], d) for b, d in zip(_BASES, self.dims, strict=True) if d != 0]
        pairs += [("rad", self.rad)] if self.rad else []
        num = " ".join(n if d == 1 else f"{n}^{d}" for n, d in pairs if d > 0)
        den = " ".join(n if d == -1 else f"{n}^{-d}" for n, d in pairs if d < 0)
        if not den:
            return num or "1 (dimensionless)"
        return f"{num or '1'}/{den}" if " " not in den else f"{num or '1'}/({den})"


ONE = Unit(tuple(sp.Integer(0) for _ in _BASES))
SECOND = Unit(tuple(sp.Integer(1 if b == "time" else 0) for b in _BASES))


def _name_unit(name, where, text):
    if name in _ANGLES:
        return Unit(ONE.dims, _ANGLES[name])
    quantity = getattr(_u, name, None)
    if not isinstance(quantity, _u.Quantity):
        raise SpecError(f"{where}: unit {text!r}: {name} is not a unit of sympy.physics.units "
                        "(e.g. kg, m, s, N, J, rad)")
    deps = dimsys_SI.get_dimensional_dependencies(SI.get_quantity_dimension(quantity))
    by_name = {str(d.name): sp.Rational(e) for d, e in deps.items()}
    scale = _u.convert_to(quantity, _SI_BASE).xreplace({b: 1 for b in _SI_BASE})
    if scale != 1:
        raise SpecError(f"{where}: unit {text!r}: {name} is {scale} of an SI unit; "
                        "declare units in SI (kg, m, s, N, rad)")
    return Unit(tuple(by_name.get(b, sp.Integer(0)) for b in _BASES))


def parse(text, where):
    """A declared unit string as a Unit; "" is None (not declared)."""
    text = (text or "").strip()
    if not text:
        return None
    parts = text.split("/")
    if len(parts) > 2:
        raise SpecError(f"{where}: unit {text!r}: at most one '/' (write 'kg m^2/s^2', not 'kg/s/s')")
    result = ONE
    for sign, part in zip((1, -1), parts, strict=False):   # the numerator, then the denominator if any
        part = part.strip().strip("()")
        factors = part.split()
        if not factors:
            raise SpecError(f"{where}: unit {text!r}: nothing on one side of '/'")
        for factor in factors:
            if factor == "1":
                continue
            m = _FACTOR.match(factor)
            if not m:
                raise SpecError(f"{where}: unit {text!r}: cannot read {factor!r}; write names with integer powers "
                                "separated by spaces, e.g. 'kg m^2/s'")
            result = result * _name_unit(m.group(1), where, text) ** (sign * sp.Rational(m.group(2) or 1))
    return result


class _Lattice:
    """Units that may be added to one another: those differing by a product of integer powers of
    the declared weights (none: the units must be equal)."""

    def __init__(self, weights):
        self.weights = tuple(weights)
        self.basis = sp.Matrix([list(w.dims) for w in self.weights]).T if self.weights else None

    def same(self, a, b):
        if a == b:
            return True
        if self.basis is None:
            return False
        diff = sp.Matrix(list((a / b).dims))
        try:
            sol, params = self.basis.gauss_jordan_solve(diff)
        except ValueError:
            return False
        sol = sol.subs({t: 0 for t in params})
        return all(c.is_integer for c in sol)


STRICT = _Lattice(())


def _show(expr):
    return sp.sstr(expr)


def _in(where, expr):
    """Where a sum deep in expr is refused: the field and the whole expression."""
    return f"{where}, in {_show(expr)}"


def unit_of(expr, table, where, lattice=STRICT):
    """The unit of expr from table {symbol: Unit or None}; None where a symbol has no declared unit.
    Raises SpecError at the first sum of unlike units or function of a quantity with a unit."""
    expr = sp.sympify(expr)
    if expr.is_Symbol:
        return table.get(expr)
    if expr == 0:
        return None            # 0 is in every unit
    if expr.is_Number or expr.is_NumberSymbol:
        return ONE
    if expr.is_Add:
        terms = [(t, unit_of(t, table, where, lattice)) for t in expr.args]
        known = [(t, k) for t, k in terms if k is not None]
        for t, k in known[1:]:
            if not lattice.same(k, known[0][1]):
                raise SpecError(f"{where}: {_show(expr)} adds {_show(known[0][0])} in {known[0][1]} "
                                f"to {_show(t)} in {k}; the terms of a sum must have one unit")
        return known[0][1] if known and len(known) == len(terms) else None
    if expr.is_Mul:
        factors = [unit_of(factor, table, where, lattice) for factor in expr.args]   # each checked inside
        if any(k is None for k in factors):
            return None
        result = ONE
        for k in factors:
            result = result * k
        return result
    if expr.is_Pow:
        exp_unit = unit_of(expr.exp, table, where, lattice)
        if exp_unit is not None and not exp_unit.dimensionless:
            raise SpecError(f"{where}: the exponent of {_show(expr)} is in {exp_unit}; an exponent is dimensionless")
        base = unit_of(expr.base, table, where, lattice)
        if base is None:
            return None
        if expr.exp.is_Rational:
            return base ** expr.exp
        if not base.dimensionless:
            raise SpecError(f"{where}: {_show(expr)} raises {_show(expr.base)} in {base} to a symbolic power; "
                            "only a dimensionless base may have one")
        return ONE
    if isinstance(expr, (sp.Abs, Wrap)):
        return unit_of(expr.args[0], table, where, lattice)
    if isinstance(expr, sp.Function):
        for arg in expr.args:
            k = unit_of(arg, table, where, lattice)
            if k is not None and not k.dimensionless:
                raise SpecError(f"{where}: the argument of {_show(expr)} is {_show(arg)} in {k}; the argument of "
                                f"{expr.func.__name__} must be dimensionless (an angle in rad, or a ratio)")
        return ONE
    return None


def _expect(where, expr, want, table, lattice=STRICT):
    got = unit_of(expr, table, _in(where, expr), lattice)
    if got is not None and want is not None and not lattice.same(got, want):
        raise SpecError(f"{where}: {_show(expr)} is in {got}, but it must be in {want}")
    return got


def _units(decls, where):
    return {d.symbol: parse(d.unit, f"{where}: {d.name}") for d in decls}


def check(spec):
    """Every expression of the spec, from its declared units; the first mismatch is a SpecError."""
    model = spec.model
    table = {}
    for name in ("pose", "velocities", "forces", "parameters"):
        table.update(_units(getattr(model, name), f"model.{name}"))
    pose = [table[d.symbol] for d in model.pose]
    nu = [table[d.symbol] for d in model.velocities]
    force = [table[d.symbol] for d in model.forces]
    table.update({z: k for z, k in zip(model.z, nu, strict=True)})
    for i, (row, p) in enumerate(zip(model.kinematics, pose, strict=True)):
        _expect(f"model.kinematics[{i}] (the rate of {model.pose[i].name})", row,
                None if p is None else p / SECOND, table)
    mass = sp.Matrix(model.mass)
    for i, f in enumerate(force):
        for j, n in enumerate(nu):
            if mass[i, j] != 0:
                want = None if f is None or n is None else f / (n / SECOND)
                _expect(f"model.mass[{i}, {j}] (times the rate of {model.velocities[j].name}, in "
                        f"{model.forces[i].name})", mass[i, j], want, table)
        for name in ("coriolis", "damping"):
            _expect(f"model.{name}[{i}] (a force in {model.forces[i].name})", getattr(model, name)[i], f, table)
    for law in spec.laws:
        _check_law(law, model, dict(table), nu, force)


def _check_law(law, model, table, nu, force):
    w = f"law {law.name}"
    for d in law.chart.coordinates:
        if d.symbol not in table or table[d.symbol] is None:
            table[d.symbol] = parse(d.unit, f"{w}: chart {law.chart.name}: {d.name}")
    table.update(_units(law.gains, f"{w}: gains"))
    table.update(_units(law.inputs, f"{w}: inputs"))
    table.update(_units(law.states, f"{w}: states"))
    for i, (row, d) in enumerate(zip(law.xc_dot, law.states, strict=True)):
        want = table[d.symbol]
        _expect(f"{w}: state_dynamics[{i}] (the rate of the controller state {d.name})", row,
                None if want is None else want / SECOND, table)
    for unknown, estimate in (law.estimates or {}).items():
        _expect(f"{w}: estimates[{unknown}] (the estimate of the unknown {unknown})", estimate, table.get(unknown),
                table)
    if law.chart.of_state is not None:
        for c, expr in law.chart.of_state.items():
            _expect(f"{w}: chart {law.chart.name}, coordinate {c}", expr, table.get(c), table)
    for i, (row, n) in enumerate(zip(law.alpha, nu, strict=True)):
        _expect(f"{w}: alpha[{i}] (the virtual {model.velocities[i].name})", row, n, table)
    lattice = _Lattice(parse(t, f"{w}: unit_weights") for t in law.unit_weights) if law.unit_weights else STRICT
    if law.tau is not None:   # an explicit law: its forces, and V with its target when given
        _check_explicit(w, law, model, table, force, lattice)
        return
    if law.gains and all(table[g.symbol] is None for g in law.gains):
        # no gain declares a unit: the law opted out of its rules; the sums inside it are still checked
        for name in ("error_dynamics", "lyapunov_kinematic", "target"):
            value = getattr(law, name)
            for c in (value if isinstance(value, sp.MatrixBase) else [value]):
                unit_of(c, table, _in(f"{w}: {name}", c), lattice)
        return
    for i, (row, f) in enumerate(zip(law.error_dynamics, force, strict=True)):
        _expect(f"{w}: error_dynamics[{i}] (M z_dot, a force in {model.forces[i].name})", row, f, table, lattice)
    z = sp.Matrix(model.z)
    weight = sp.Matrix(model.mass) if law.z_weight is None else sp.Matrix(law.z_weight) * sp.Matrix(model.mass)
    z_part = sp.expand((z.T * weight * z)[0] / 2)
    v1 = unit_of(law.lyapunov_kinematic, table, _in(f"{w}: lyapunov_kinematic", law.lyapunov_kinematic), lattice)
    vz = unit_of(z_part, table, _in(f"{w}: z^T W M z / 2 of V", z_part), lattice)
    if v1 is not None and vz is not None and not lattice.same(v1, vz):
        raise SpecError(f"{w}: V = V1 + z^T W M z / 2 adds V1 = {_show(law.lyapunov_kinematic)} in {v1} to "
                        f"z^T W M z / 2 in {vz}; V1 and the z-part of V must have one unit "
                        "(or declare the law's unit_weights)")
    v = vz if vz is not None else v1
    _expect(f"{w}: target (V_dot, the unit of V per second)", law.target, None if v is None else v / SECOND, table,
            lattice)
    _check_conditions(w, law, table)


def _check_explicit(w, law, model, table, force, lattice):
    for i, (row, f) in enumerate(zip(law.tau, force, strict=True)):
        _expect(f"{w}: tau[{i}] (the force {model.forces[i].name})", row, f, table)
    if law.lyapunov is not None:
        v = unit_of(law.lyapunov, table, _in(f"{w}: lyapunov", law.lyapunov), lattice)
        _expect(f"{w}: target (V_dot, the unit of V per second)", law.target, None if v is None else v / SECOND,
                table, lattice)
    _check_conditions(w, law, table)


def _check_conditions(w, law, table):
    for cond in law.conditions:
        where = f"{w}: condition {cond.name}"
        units = [(label, unit_of(e, table, _in(f"{where}, {label}", e)))
                 for label, e in (*cond.rates, cond.than)]
        units = [(label, k) for label, k in units if k is not None]
        for label, k in units[1:]:
            if k != units[0][1]:
                raise SpecError(f"{where}: the rate {units[0][0]} is in {units[0][1]} and {label} in {k}; "
                                "a condition compares rates of one unit")
