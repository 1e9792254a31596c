"""Kernels printed a second time, as static inline C functions with call-free maths, from a CasADi
SX function's algorithm: the public controller calls (api.c.j2) and the adaptive steppers
(adaptive.c.j2) call them in their own translation unit, so the compiler inlines them and no call,
argument array or `arg ? arg[j] : 0` load is left, and no libm call inside makes it spill.

The same instructions in the same order as CasADi's code generator prints them into the kernels
file, with sin, cos, hypot (and atan2) through the call-free forms of the fastmath header (fm_*_nc):
bit for bit the kernels' fm_sin/fm_cos wherever they stay in their proven domain. Outside it the
printed kernel writes nothing and returns nonzero, and the caller evaluates CasADi's kernel instead
(libm's maths there), so every value a caller sees is CasADi's kernel's, bit for bit:
tests/test_c_inline_kernels.py and tests/test_c_adaptive_inline.py compare them. Only CasADi's
public instruction API is read, through derivations/soa_c.py's statements() (one walk, one table).
"""
import casadi as ca

from .soa_c import statements

# THE op -> C form of the printed kernels' maths, where it differs from soa_c's (a libm call): the
# call-free forms of the fastmath header, which or 1 into the kernel's flag `bad` outside their
# proven domain. An op not listed keeps libm's call.
CALL_FREE = {
    ca.OP_SIN: "{P}fm_sin_nc({a},&bad)",
    ca.OP_COS: "{P}fm_cos_nc({a},&bad)",
    ca.OP_HYPOT: "{P}fm_hypot_nc({a},{b},&bad)",
    ca.OP_ATAN2: "{P}fm_atan2_cf({a},{b},&bad)",   # libm's unless -D<PREFIX>INLINE_ATAN2 (fastmath.h.j2)
}
# what a printed kernel names itself: an input or output of the function must not clash with them
_RESERVED = {"in", "bad"}


def inline_kernel(fn, cname, prefix, forms=None, finite_output=False):
    """C text of `static inline unsigned cname(const real *<in0>, const real *<in1>, const real *<in2>,
    const real *in, real *<out>)` for a function of three arrays (s or xi, p, k) and a law's scalar
    inputs (read from `in`, in order) with one output; `prefix` is the library's C prefix and `forms`
    the maths' C forms (CALL_FREE by default). Returns 0 with the output written, or nonzero with
    nothing written when an argument of the call-free maths fell outside its proven domain (a NaN or
    Inf too). The output is written after every input has been read, so it may alias one. The
    call-free maths are always inlined into it (fastmath.h.j2's FM_INLINE), so no call is left.

    finite_output=True also flags an output whose sum is not finite (an Inf or a NaN among them, or
    finite values whose sum overflows): a caller that writes the output only when it is finite then
    tests it on registers and never copies it, and its slow path decides."""
    forms = CALL_FREE if forms is None else forms
    names = [fn.name_in(i) for i in range(fn.n_in())]
    out = fn.name_out(0) if fn.n_out() == 1 else None
    if out is None or fn.n_in() < 3 or _RESERVED & {*names[:3], out} or len({*names[:3], out}) != 4:
        raise ValueError(f"{fn.name()}: not a kernel of three arrays, scalar inputs and one output")
    if any(fn.nnz_in(i) != 1 for i in range(3, fn.n_in())):
        raise ValueError(f"{fn.name()}: the inputs after the third must be scalars")
    read = {n: n + "[{i}]" for n in names[:3]} | {n: f"in[{i}]" for i, n in enumerate(names[3:])}
    real = prefix + "real"
    n_out = fn.nnz_out(0)
    body, used, read_args, _, _ = statements(fn, names, read, "y{i}",
                                             forms={op: f.replace("{P}", prefix) for op, f in forms.items()})
    decl = [f"{real} " + ", ".join([f"w{i}" for i in sorted(used)] + [f"y{i}" for i in range(n_out)]) + ";",
            "unsigned bad = 0;"]
    unused = [f"(void){a};" for a in (*names[:3], "in") if a not in read_args]
    finite = ([f"bad |= (unsigned)!(({' + '.join(f'y{i}' for i in range(n_out))}) * 0 == 0);   /* NaN if one is not finite */"]
              if finite_output else [])
    tail = [*finite, "if (bad) return bad;   /* outside the proven domain: the caller calls CasADi's kernel */",
            *(f"{out}[{i}]=y{i};" for i in range(n_out)), "return 0;"]
    lines = "\n".join("  " + line for line in [*decl, *unused, *body, *tail])
    params = ", ".join(f"const {real} *{n}" for n in (*names[:3], "in"))
    return (f"/* {fn.name()}, inline and call-free: {fn.n_instructions()} instructions */\n"
            f"static inline unsigned {cname}({params},\n    {real} *{out}) {{\n{lines}\n}}\n")
