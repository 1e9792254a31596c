"""Issue 3, the checks across builds and runs:

- the float build (AUVPOLAR_SINGLE) against the double build at the 10^4 sample points;
- the Cortex-M4F cross-compile (arm-none-eabi-gcc, hard float): no diagnostic, no heap symbol,
  no mutable static data, stack frames of a known size, and in the float build no double
  precision call left in the kernels;
- `make derive` twice (different hash seeds, different output folders) gives the same bytes, and
  every generated text file opens with the banner and holds no absolute path or timestamp.
"""
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import reference as R
import toolchains

from auvpolar import clib
from auvpolar.paths import generated_dir

# ------------------------------------------------------------------ float against double
# Bounds picked from the measurement with margin (measured at the sample, Dec 2026:
# to_polar 1.0e-7, plant 1.6e-7, tau_paper 3.0e-7, tau_corrected 3.0e-7, tau_cartesian 2.7e-6,
# rk4_step paper 7.4e-7, corrected 1.0e-6, cartesian 6.2e-7).
FLOAT_BOUND = {"to_polar": 1e-6, "plant": 1e-6, "tau_paper": 1e-6, "tau_corrected": 1e-6,
               "tau_cartesian": 1e-5, "rk4_step_paper": 1e-5, "rk4_step_corrected": 1e-5,
               "rk4_step_cartesian": 1e-5}


@pytest.fixture(scope="module")
def float_vs_double():
    """Both builds at the sample rounded to float32 (the same inputs for both): the difference is
    the float build's arithmetic alone."""
    pts = {k: v.astype(np.float32).astype(np.float64) for k, v in R.sample().items()}
    return R.clib_outputs(clib.load(), pts), R.clib_outputs(clib.load(single=True), pts)


@pytest.mark.parametrize("function", sorted(FLOAT_BOUND))
def test_float_build_against_double(float_vs_double, function):
    """err = |float - double| / scale, scale the term sum of the mpmath reference (reference.py),
    at most FLOAT_BOUND[function] at every point; and not below the float epsilon everywhere
    (the float build really computes in float)."""
    (st_d, out_d), (st_f, out_f) = (d[function] for d in float_vs_double)
    assert np.all(st_d == 0) and np.all(st_f == 0)
    _, scale = R.reference_for(function)
    err = R.rel_err(out_f, out_d, scale)
    w, i = R.worst(err)
    assert w <= FLOAT_BOUND[function], (f"{function}: float vs double {w:.3e} > {FLOAT_BOUND[function]:g} "
                                        f"at point {i}: {out_f[i]} vs {out_d[i]}")
    assert w > np.finfo(np.float32).eps / 4, f"{function}: no float rounding visible ({w:.1e})"


# ------------------------------------------------------------------ Cortex-M4F
ARM_CC = toolchains.find("arm-none-eabi-gcc")
# the library's strict flags (spec.json's, -ffp-contract=off included: the M4F's FPU has FMA too)
ARM_FLAGS = [*clib.STRICT, "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-fstack-usage", "-c"]
SINGLE = ["-DAUVPOLAR_SINGLE", "-fsingle-precision-constant"]
needs_arm = pytest.mark.needs("arm-none-eabi-gcc")
BUILDS = ["double", "single"]
HEAP_NAMES = {"malloc", "calloc", "realloc", "free", "sbrk", "_sbrk", "_malloc_r", "_calloc_r", "_realloc_r",
              "_free_r", "_sbrk_r", "aligned_alloc", "memalign", "posix_memalign"}


def arm(tool):
    return str(Path(ARM_CC).with_name(f"arm-none-eabi-{tool}"))


_arm_cache = {}


# The batch's blocks are sized for a host's vector unit (64 trajectories, 13 KB of stack); on a
# microcontroller it is built with AUVPOLAR_BLOCK 2, which its header allows.
ARM_BATCH = ["-DAUVPOLAR_BLOCK=2"]


def arm_build(build, out_root):
    """Compile every generated C file; {source stem: (CompletedProcess, object, .su file)}."""
    if build not in _arm_cache:
        out = Path(out_root) / build
        out.mkdir(parents=True, exist_ok=True)
        src = generated_dir() / "c"
        res = {}
        for name in clib.SOURCES:
            obj = out / name.replace(".c", ".o")
            cmd = [ARM_CC, *ARM_FLAGS, *(SINGLE if build == "single" else []),
                   *(ARM_BATCH if name == clib.BATCH else []), "-I", str(src), str(src / name), "-o", str(obj)]
            res[obj.stem] = (subprocess.run(cmd, capture_output=True, text=True), obj, obj.with_suffix(".su"))
        _arm_cache[build] = res
    return _arm_cache[build]


@pytest.fixture(scope="module")
def arm_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("arm")


def _objects(build, arm_dir):
    res = arm_build(build, arm_dir)
    for stem, (proc, _obj, _) in res.items():
        assert proc.returncode == 0, f"{build} {stem}.c does not compile for Cortex-M4F:\n{proc.stderr[:3000]}"
        assert proc.stderr == "", f"{build} {stem}.c: diagnostics\n{proc.stderr[:3000]}"
    return res


def undefined(obj):
    out = subprocess.run([arm("nm"), "-u", str(obj)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


def sizes(obj):
    out = subprocess.run([arm("size"), str(obj)], capture_output=True, text=True, check=True).stdout
    text, data, bss = out.splitlines()[1].split()[:3]
    return int(text), int(data), int(bss)


def stack_frames(su):
    """[(function, bytes, qualifier)] from a -fstack-usage file."""
    rows = []
    for line in Path(su).read_text().splitlines():
        where, size, qual = line.rsplit("\t", 2)
        rows.append((where.rsplit(":", 1)[-1], int(size), qual))
    return rows


@needs_arm
@pytest.mark.parametrize("build", BUILDS)
def test_arm_compiles_without_diagnostics(build, arm_dir):
    _objects(build, arm_dir)


@needs_arm
@pytest.mark.parametrize("build", BUILDS)
def test_arm_no_heap_no_static_state(build, arm_dir):
    """No allocator symbol is referenced, and no object has .data or .bss: nothing mutable is static."""
    for stem, (_, obj, _) in _objects(build, arm_dir).items():
        heap = sorted(undefined(obj) & HEAP_NAMES)
        assert not heap, f"{build} {stem}.o references {heap}"
        text, data, bss = sizes(obj)
        assert text > 0 and data == 0 and bss == 0, (stem, text, data, bss)


@needs_arm
@pytest.mark.parametrize("build", BUILDS)
def test_arm_stack_frames_are_static_and_small(build, arm_dir):
    """Every frame is of a size known at compile time ('static', no VLA or alloca), the largest
    under 3 KiB. Measured, double build: 472 bytes in auvpolar_k_rk4_step_corrected; the batch's
    run_block with AUVPOLAR_BLOCK 2: 656 bytes; since issue 10 the run struct carries the adaptive
    methods' state (DOP853's 16 stages, RODAS4's Jacobian): auvpolar_simulate 2208 bytes, the
    batch's run_adaptive 2480 (float build: 1336 and 1608); the batch's lanes of the explicit pairs
    (run_share, AUVPOLAR_BLOCK 2, the scalar loop's run struct kept out of its frame) 2512 (1624); the
    truth plant's adaptive run (run_truth_adaptive: DOP853's 16 stages, their forces and the dense
    output of x, its stepper inlined) 2912."""
    frames = [f for _, _, su in _objects(build, arm_dir).values() for f in stack_frames(su)]
    assert frames
    dynamic = [f for f in frames if f[2] != "static"]
    assert not dynamic, dynamic
    worst = max(frames, key=lambda f: f[1])
    assert worst[1] <= 3072, worst


DOUBLE_MATH = re.compile(r"^(sin|cos|tan|atan2|atan|sqrt|ceil|floor|fabs|pow|exp|log|fmod|hypot|__aeabi_d\w*|"
                         r"__aeabi_\w*2d)$")


@needs_arm
def test_arm_single_kernels_call_no_double_math(arm_dir):
    """In the float build the kernels call only the f-suffixed maths and no soft-double helper."""
    _, obj, _ = _objects("single", arm_dir)["auvpolar_kernels"]
    left = sorted(s for s in undefined(obj) if DOUBLE_MATH.match(s))
    assert not left, f"double precision left in the float kernels: {left}"


@needs_arm
def test_arm_double_kernels_reference_the_double_maths(arm_dir):
    """Guards the check above against a pattern that never matches: the double kernels do hit it."""
    _, obj, _ = _objects("double", arm_dir)["auvpolar_kernels"]
    # e is a hypot since issue 8 (x^2 + y^2 overflowed above 1e154)
    assert {"sin", "cos", "atan2", "hypot", "__aeabi_dmul"} <= {s for s in undefined(obj) if DOUBLE_MATH.match(s)}


# ------------------------------------------------------------------ determinism, banner
ROOT = Path(__file__).resolve().parents[1]
BANNER = "Do not edit"
ABSOLUTE = ("/work", "/root", "/tmp", "/home", "/Users", "C:\\")
TIMESTAMP = re.compile(r"\b(19|20)\d\d-[01]\d-[0-3]\d\b|\b[0-2]\d:[0-5]\d:[0-5]\d\b|"
                       r"\b(Mon|Tue|Wed|Thu|Fri|Sat|Sun) (Jan|Feb|Mar|Apr|May|Jun|Jul|Aug|Sep|Oct|Nov|Dec)\b")


@pytest.fixture(scope="module")
def two_derivations(tmp_path_factory):
    """`python -m derivations.derive --spec specs/yang.py --out DIR` twice, at once, with PYTHONHASHSEED 0 and 123."""
    base = tmp_path_factory.mktemp("derive")
    runs = []
    for seed, name in (("0", "a"), ("123", "b")):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        runs.append((base / name, subprocess.Popen([sys.executable, "-m", "derivations.derive",
                                                     "--spec", "specs/yang.py", "--out", str(base / name)],
                                                    cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                                    text=True)))
    for _out, proc in runs:
        stdout, stderr = proc.communicate(timeout=600)
        assert proc.returncode == 0, stderr
    return [out for out, _ in runs]


def _files(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(Path(folder).rglob("*")) if p.is_file()}


def test_derive_twice_gives_the_same_bytes(two_derivations):
    a, b = (_files(d) for d in two_derivations)
    assert sorted(a) == sorted(b) and len(a) > 10
    differ = [name for name in a if a[name] != b[name]]
    assert not differ, f"derive is not deterministic: {differ} differ between PYTHONHASHSEED=0 and 123"
    assert {"c/auvpolar.h", "c/auvpolar.c", "c/auvpolar_kernels.c", "c/Makefile", "casadi/MANIFEST.txt"} <= set(a)


def _check_texts(folder):
    files = _files(folder)
    problems = []
    blobs = sorted(n for n in files if n.endswith(".casadi"))
    manifest = files["casadi/MANIFEST.txt"].decode()
    for name, data in files.items():
        if name.endswith(".casadi"):   # CasADi serialization: no comment syntax; MANIFEST.txt lists it
            if f"\n{Path(name).stem} | " not in manifest:
                problems.append(f"{name}: not in casadi/MANIFEST.txt")
            continue
        text = data.decode("utf-8")
        if BANNER not in "\n".join(text.splitlines()[:3]):
            problems.append(f"{name}: no '{BANNER}' banner in its first lines")
        for bad in ABSOLUTE:
            if bad in text:
                problems.append(f"{name}: absolute path {bad!r}")
        m = TIMESTAMP.search(text)
        if m:
            problems.append(f"{name}: timestamp-like {m[0]!r}")
    assert blobs, "no serialized CasADi function"
    return problems


@pytest.mark.parametrize("which", ["generated", "fresh"])
def test_generated_text_files_carry_banner_and_no_path_or_time(which, two_derivations):
    folder = generated_dir() if which == "generated" else two_derivations[0]
    problems = _check_texts(folder)
    assert not problems, "\n".join(problems)


def test_kernel_banner_counts_operations():
    """The kernels' banner states the operation count of every C kernel."""
    head = (generated_dir() / "c" / "auvpolar_kernels.c").read_text()[:4000]
    for name in ("to_polar", "plant", "tau_paper", "tau_corrected", "tau_cartesian",
                 "rk4_step_paper", "rk4_step_corrected", "rk4_step_cartesian"):
        assert re.search(rf"auvpolar_k_{name}: \d+ ops \(", head), name


@pytest.mark.needs("nm")
def test_host_single_kernels_call_no_double_math(tmp_path):
    """With the host gcc (glibc's <tgmath.h> works), the float kernels call only float maths."""
    src = generated_dir() / "c"
    obj = tmp_path / "k.o"
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", *SINGLE, "-I", str(src),
                    "-c", str(src / "auvpolar_kernels.c"), "-o", str(obj)], check=True, capture_output=True)
    out = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True).stdout
    calls = {line.split()[-1] for line in out.splitlines() if line.strip()}
    assert not {c for c in calls if DOUBLE_MATH.match(c)}, calls
    assert {"sinf", "cosf", "atan2f", "sqrtf"} & calls
