"""Writes the CasADi functions (.casadi) and the C library (kernels from CasADi's code
generator, the plain API around them) into generated/."""
import os
from pathlib import Path
import tempfile

import casadi as ca
import sympy as sp

from . import section4
from .casadi_functions import op_count
from .report import BANNER, GENERATOR
from .soa_c import soa_kernel

TEMPLATES = Path(__file__).parent / "c_templates"
KERNEL_PREFIX = "auvk_"
C_FUNCTIONS = ("to_polar", "plant", "tau_paper", "tau_corrected", "tau_cartesian",
               "rk4_step_paper", "rk4_step_corrected", "rk4_step_cartesian")


def _ops_line(fn):
    ops = op_count(fn)
    return f"{sum(ops.values())} ops (" + ", ".join(f"{k} {v}" for k, v in ops.items()) + ")"


def casadi_files(specs):
    files, manifest = {}, [f"# {BANNER}", "#", "# CasADi functions serialized with casadi " + ca.__version__ +
                           "; load with casadi.Function.load or auvpolar.generated.", "#",
                           "# name | signature | cost | source"]
    with tempfile.TemporaryDirectory() as tmp:
        for spec in specs:
            fn = spec.function()
            path = os.path.join(tmp, spec.name + ".casadi")
            fn.save(path)
            files[f"casadi/{spec.name}.casadi"] = Path(path).read_bytes()
            manifest.append(f"{spec.name} | {fn} | {_ops_line(fn)} | {spec.doc}")
    files["casadi/MANIFEST.txt"] = "\n".join(manifest) + "\n"
    return files


def _fill(name, **extra):
    text = (TEMPLATES / name).read_text().replace("@BANNER@", BANNER)
    for key, val in extra.items():
        text = text.replace(f"@{key}@", val)
    return text


def _kernels(specs):
    by_name = {s.name: s for s in specs}
    cg = ca.CodeGenerator("auvpolar_kernels", {"with_header": True, "verbose": False})
    cg.add_include("auvpolar_types.h", True)
    lines = []
    for name in C_FUNCTIONS:
        fn = by_name[name].function(KERNEL_PREFIX + name)
        cg.add(fn)
        lines.append(f" *   {KERNEL_PREFIX + name}: {_ops_line(fn)}")
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + os.sep)
        c_src = Path(tmp, "auvpolar_kernels.c").read_text()
        h_src = Path(tmp, "auvpolar_kernels.h").read_text()
    head = (f"/* {BANNER}\n * Kernels written by CasADi {ca.__version__}'s code generator from the SX graphs of\n"
            f" * {GENERATOR}; operation counts (one call):\n" + "\n".join(lines) + "\n */\n")
    # CasADi's kernels take work pointers (iw, w, mem) that straight-line SX code never reads
    pragma = "#if defined(__GNUC__)\n#pragma GCC diagnostic ignored \"-Wunused-parameter\"\n#endif\n"
    return head + pragma + c_src, head + h_src


def _example():
    p = ", ".join(section4.PARAMS[k] for k in ("m_u", "m_v", "m_r", "d_u", "d_v", "d_r"))
    k = ", ".join(section4.GAINS[f"k{i}"] for i in range(1, 6))
    s0 = ", ".join(sp.ccode(sp.N(v, 17)) for v in section4.initial_state())
    return _fill("example.c", P=p, K=k, S0=s0)


def _batch(specs):
    by_name = {s.name: s for s in specs}
    kernels = "\n".join(soa_kernel(by_name[f"rk4_step_{law}"].function(), f"soa_rk4_step_{law}")
                         for law in ("paper", "corrected", "cartesian"))
    return _fill("auvpolar_batch.c", KERNELS=kernels)


def c_files(specs):
    kernels_c, kernels_h = _kernels(specs)
    return {
        "c/auvpolar_kernels.c": kernels_c,
        "c/auvpolar_kernels.h": kernels_h,
        "c/auvpolar_types.h": _fill("auvpolar_types.h"),
        "c/auvpolar.h": _fill("auvpolar.h"),
        "c/auvpolar.c": _fill("auvpolar.c"),
        "c/auvpolar_batch.c": _batch(specs),
        "c/example.c": _example(),
        "c/Makefile": _fill("Makefile"),
    }
