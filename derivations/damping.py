"""The damping cancelled at the virtual control alpha, not at the velocity nu.

A law that cancels D(nu) nu with the model's coefficients leaves (D_model - D_water)(nu) nu in the
closed loop when the coefficients are wrong. That is quadratic in nu and beats any linear gain at
speed: on the BlueROV2 Heavy a sway damping 16 % below the model's ran away to v = 1e13 m/s in 2 s.
Cancelling D(alpha) alpha instead, and leaving -(D(nu) nu - D(alpha) alpha) in M z_dot, keeps the
water's damping on the law's side. For a diagonal D with components d w + d_q |w| w (d, d_q >= 0)
each component is increasing in w, so V-dot gains only non-positive terms, by the identity

    z (|u| u - |a| a) = (|u| + |a|)/2 z^2 + (|u| + |a|)/2 (|u| - |a|)^2,    u = z + a,

which holds modulo |u|^2 = u^2 and |a|^2 = a^2 (derivations.algebra's canonical form decides it,
so the law's vdot-target obligation checks it, and target-negative reads its weights' signs).
"""
from dataclasses import dataclass

import sympy as sp

from .algebra import nonnegative_by_form
from .spec import SpecError


@dataclass(frozen=True)
class DampingAtAlpha:
    m_z_dot: sp.Matrix     # the term of the law's error_dynamics (M z_dot)
    v_dot: sp.Expr         # what it adds to V-dot, in the target's sign structure


def components(model):
    """[(d, d_q)] of a diagonal damping D(nu) nu with components d nu_i + d_q |nu_i| nu_i, each
    coefficient non-negative by its form; a SpecError names the component that is not."""
    out = []
    for i, (w, d_i) in enumerate(zip(model.nu, model.damping, strict=True)):
        lin, quad = sp.Integer(0), sp.Integer(0)
        for t in sp.Add.make_args(sp.expand(d_i)):
            if t.has(sp.Abs(w)) and (c := sp.simplify(t / (sp.Abs(w) * w))).free_symbols.isdisjoint(model.nu):
                quad += c
            elif (c := sp.simplify(t / w)).free_symbols.isdisjoint(model.nu):
                lin += c
            else:
                raise SpecError(f"model {model.name}: damping component {i} ({sp.sstr(d_i)}): the damping at the "
                                f"virtual control needs d*{w} + d_q*Abs({w})*{w}, each coefficient free of nu")
        for name, c in (("linear", lin), ("quadratic", quad)):
            if c != 0 and not nonnegative_by_form(c):
                raise SpecError(f"model {model.name}: damping component {i}: the {name} coefficient {sp.sstr(c)} "
                                "is not non-negative by its form (a symbol declared positive or nonnegative, a "
                                "positive number): the damping must increase with the velocity")
        out.append((lin, quad))
    return out


def at_virtual_control(model, alpha, weight):
    """The error-dynamics term and the V-dot terms of a law that cancels D(alpha) alpha, where V
    carries z^T (weight M) z / 2 (weight: the scalar of z_weight = weight * I; 1 without one)."""
    z = sp.Matrix(model.z)
    m_z_dot, v_dot = [], sp.Integer(0)
    for (lin, quad), z_i, a_i in zip(components(model), z, alpha, strict=True):
        u_i = z_i + a_i
        m_z_dot.append(-lin * z_i - quad * (sp.Abs(u_i) * u_i - sp.Abs(a_i) * a_i))
        mean = (sp.Abs(u_i) + sp.Abs(a_i)) / 2
        v_dot += -weight * lin * z_i**2 - weight * quad * mean * z_i**2 \
            - weight * quad * mean * (sp.Abs(u_i) - sp.Abs(a_i))**2
    return DampingAtAlpha(sp.Matrix(m_z_dot), v_dot)
