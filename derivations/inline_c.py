"""A right-hand side printed a second time, as a static inline C function, from a CasADi SX
function's algorithm: the adaptive steppers call it in their own translation unit, so the compiler
inlines it into every stage and no call, argument array or `arg ? arg[j] : 0` load is left.

The same instructions in the same order as CasADi's code generator prints them into the kernels
file (and with the same maths headers in scope), so the values are the same bit for bit: a test
runs the adaptive steppers through both (tests/test_c_adaptive_inline.py). Only CasADi's public
instruction API is read, through derivations/soa_c.py's statements() (one walk, one operation table).
"""
from .soa_c import statements


def inline_rhs(fn, cname, prefix):
    """C text of `static inline int cname(const real *s, const real *p, const real *k,
    const real *in, real *o)` for a right-hand side of (s, p, k, inputs...) with one output;
    `prefix` is the library's C prefix. Returns 0, as CasADi's straight-line kernels do."""
    names = [fn.name_in(i) for i in range(fn.n_in())]
    if fn.n_out() != 1 or names[:3] != ["s", "p", "k"]:
        raise ValueError(f"{fn.name()}: not a right-hand side of (s, p, k, inputs...)")
    # a law's scalar inputs (any name after k) are read from its inputs array `in`, in order
    read = {"s": "s[{i}]", "p": "p[{i}]", "k": "k[{i}]"} | {n: f"in[{i}]" for i, n in enumerate(names[3:])}
    real = prefix + "real"
    body, used, read_args, _, _ = statements(fn, names, read, "o[{i}]")
    decl = f"{real} " + ", ".join(f"w{i}" for i in sorted(used)) + ";"
    lines = "\n".join("  " + line for line in [decl, *body])
    unused = "".join(f"  (void){a};\n" for a in ("p", "k", "in") if a not in read_args)
    return (f"/* {fn.name()}, inline: {fn.n_instructions()} instructions */\n"
            f"static inline int {cname}(const {real} *s, const {real} *p, const {real} *k, const {real} *in,\n"
            f"    {real} *o) {{\n{unused}{lines}\n  return 0;\n}}\n")
