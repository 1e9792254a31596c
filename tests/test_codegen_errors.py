"""Issue 3: every status code of generated/c/auvpolar.h, produced by an input and checked, in the
double and the float build.

Every output buffer is filled with a sentinel before the call; on error it must still hold it bit
for bit (auvpolar_rk4_step works in place: the state must be unchanged). The codes are read from
the header, and a test checks that the table below produces each one of them.
"""
import ctypes
import json
import math
import re

import numpy as np
import pytest

from auvpolar import clib
from auvpolar.paths import generated_dir
from derivations import section4

MANIFEST = json.loads((generated_dir() / "spec.json").read_text())
HEADER = (generated_dir() / "c" / MANIFEST["c"]["header"]).read_text()
MP = MANIFEST["c"]["macro_prefix"]
# the codes by their name without the prefix, and the laws by id, from the manifest
CODES = {st["name"].removeprefix(MP): st["value"] for st in MANIFEST["c"]["status"]}
LAWS = {law["id"]: law["index"] for law in MANIFEST["laws"]}
E_MIN = {"single": MANIFEST["c"]["constants"]["E_MIN_SINGLE"], "double": MANIFEST["c"]["constants"]["E_MIN"]}
# the status that names a parameter's or a gain's sign constraint
P_NAMES = [d["name"] for d in MANIFEST["model"]["parameters"]]
K_NAMES = [g["name"] for g in MANIFEST["laws"][0]["gains"]]
P_CODE = [f"ERR_{n.upper()}" for n in P_NAMES]
K_CODE = [f"ERR_{n.upper()}" for n in K_NAMES]
SENTINEL = 1234.5   # exact in float and double

S = [3.0, -4.0, 0.5, 1.0, 0.2, 0.1]          # e = 5
XI = [5.0, 0.3, 1.0, 0.2, 0.1]
P = [float(section4.PARAMS[k]) for k in ("m_u", "m_v", "m_r", "d_u", "d_v", "d_r")]
K = [float(section4.GAINS[f"k{i}"]) for i in range(1, 6)]
TAU = [1.0, 2.0, 0.5]


@pytest.fixture(scope="module", params=["double", "single"])
def lib(request):
    return clib.load(single=request.param == "single")


def _prec(lib):
    return "single" if lib.single else "double"


def _big(lib):
    """A finite input whose square overflows the build's real type."""
    return float(np.sqrt(np.finfo(lib.real).max) * 10)


def with_(base, i, value):
    out = list(base)
    out[i] = value
    return out


class Call:
    """One C call with sentinel-filled outputs; .rc is the status, .untouched whether every output
    (and an in-place state) still holds what it held before."""

    def __init__(self, lib, fn, ins, n_out, scalars=(), null_out=False, inplace=None):
        arrays = [None if a is None else np.array(a, dtype=lib.real) for a in ins]
        out = None if null_out else np.full(n_out, SENTINEL, dtype=lib.real)
        before = None if inplace is None or arrays[inplace] is None else arrays[inplace].copy()
        ptrs = [None if a is None else lib.ptr(a) for a in arrays]
        if inplace is None:
            self.rc = fn(*ptrs[:len(ins)], *scalars, None if out is None else lib.ptr(out))
            self.untouched = out is None or bool(np.all(out == SENTINEL))
            self.output = out
        else:
            self.rc = fn(*scalars[:1], *ptrs, *scalars[1:])
            self.untouched = before is None or bool(np.array_equal(arrays[inplace].view(np.uint8),
                                                                   before.view(np.uint8)))
            self.output = arrays[inplace]


def to_polar(lib, s, **kw):
    return Call(lib, lib.dll.auvpolar_to_polar, [s], 3, **kw)


def tau_polar(law):
    def call(lib, xi, p, k, **kw):
        fn = lib.dll.auvpolar_tau_paper if law == "paper" else lib.dll.auvpolar_tau_corrected
        return Call(lib, fn, [xi, p, k], 3, **kw)
    return call


def tau_cartesian(lib, s, p, k, psi_d, **kw):
    return Call(lib, lib.dll.auvpolar_tau_cartesian, [s, p, k], 3, scalars=(psi_d,), **kw)


def plant(lib, s, tau, p, **kw):
    return Call(lib, lib.dll.auvpolar_plant, [s, tau, p], 6, **kw)


def rk4(lib, law, s, p, k, psi_d, dt):
    """auvpolar_rk4_step(law, s, p, k, in, dt) with in = (psi_d,): a law without inputs ignores it."""
    return Call(lib, lib.dll.auvpolar_rk4_step, [s, p, k, [psi_d]], 0, scalars=(law, dt), inplace=0)


NAN, INF = math.nan, math.inf


def cases(lib):
    """(expected code name, label, Call) for every error this test provokes."""
    e_min, big = E_MIN[_prec(lib)], _big(lib)
    out = []
    add = lambda code, label, call: out.append((code, label, call))
    # ---- auvpolar_to_polar
    for i in range(6):
        add("ERR_NONFINITE_INPUT", f"to_polar s[{i}]=nan", to_polar(lib, with_(S, i, NAN)))
    add("ERR_NONFINITE_INPUT", "to_polar s[0]=-inf", to_polar(lib, with_(S, 0, -INF)))
    add("ERR_ARG", "to_polar s=NULL", to_polar(lib, None))
    add("ERR_ARG", "to_polar pol=NULL", to_polar(lib, S, null_out=True))
    top = float(np.finfo(lib.real).max)
    add("ERR_NONFINITE_RESULT", "to_polar x=y=max (e overflows)", to_polar(lib, [top, top] + S[2:]))
    # ---- the polar laws' tau
    for law in ("paper", "corrected"):
        f = tau_polar(law)
        for i in range(5):
            add("ERR_NONFINITE_INPUT", f"tau_{law} xi[{i}]=nan", f(lib, with_(XI, i, NAN), P, K))
        add("ERR_NONFINITE_INPUT", f"tau_{law} p[3]=inf", f(lib, XI, with_(P, 3, INF), K))
        add("ERR_NONFINITE_INPUT", f"tau_{law} k[4]=nan", f(lib, XI, P, with_(K, 4, NAN)))
        for i, m in ((0, 0.0), (1, -1.0), (2, -0.0), (3, 0.0), (4, -1.0), (5, -0.0)):
            add(P_CODE[i], f"tau_{law} p[{i}]={m}", f(lib, XI, with_(P, i, m), K))
        for i in range(5):
            add(K_CODE[i], f"tau_{law} k[{i}]=0", f(lib, XI, P, with_(K, i, 0.0)))
        add(K_CODE[2], f"tau_{law} k[2]=-1", f(lib, XI, P, with_(K, 2, -1.0)))
        for e in (e_min / 2, 0.0, -1.0):
            add("ERR_E_SMALL", f"tau_{law} e={e:g}", f(lib, with_(XI, 0, e), P, K))
        add("ERR_ARG", f"tau_{law} xi=NULL", f(lib, None, P, K))
        add("ERR_ARG", f"tau_{law} p=NULL", f(lib, XI, None, K))
        add("ERR_ARG", f"tau_{law} k=NULL", f(lib, XI, P, None))
        add("ERR_ARG", f"tau_{law} tau=NULL", f(lib, XI, P, K, null_out=True))
        add("ERR_NONFINITE_RESULT", f"tau_{law} u=v=big", f(lib, [5.0, 0.3, big, big, 0.1], P, K))
    # ---- the Cartesian law's tau
    add("ERR_NONFINITE_INPUT", "tau_cartesian psi_d=nan", tau_cartesian(lib, S, P, K, NAN))
    add("ERR_NONFINITE_INPUT", "tau_cartesian s[5]=inf", tau_cartesian(lib, with_(S, 5, INF), P, K, 0.2))
    add("ERR_NONFINITE_INPUT", "tau_cartesian p[5]=nan", tau_cartesian(lib, S, with_(P, 5, NAN), K, 0.2))
    add(P_CODE[1], "tau_cartesian p[1]=0", tau_cartesian(lib, S, with_(P, 1, 0.0), K, 0.2))
    add(K_CODE[0], "tau_cartesian k[0]=-2", tau_cartesian(lib, S, P, with_(K, 0, -2.0), 0.2))
    add("ERR_PSI_D_RANGE", "tau_cartesian psi_d=1e7", tau_cartesian(lib, S, P, K, 1e7))
    add("ERR_PSI_D_RANGE", "tau_cartesian psi_d=-2e6", tau_cartesian(lib, S, P, K, -2e6))
    add("ERR_ARG", "tau_cartesian s=NULL", tau_cartesian(lib, None, P, K, 0.2))
    add("ERR_ARG", "tau_cartesian tau=NULL", tau_cartesian(lib, S, P, K, 0.2, null_out=True))
    add("ERR_NONFINITE_RESULT", "tau_cartesian u=v=big",
        tau_cartesian(lib, S[:3] + [big, big, 0.1], P, K, 0.2))
    # ---- auvpolar_plant
    add("ERR_NONFINITE_INPUT", "plant tau[1]=nan", plant(lib, S, with_(TAU, 1, NAN), P))
    add("ERR_NONFINITE_INPUT", "plant s[2]=inf", plant(lib, with_(S, 2, INF), TAU, P))
    add("ERR_NONFINITE_INPUT", "plant p[4]=nan", plant(lib, S, TAU, with_(P, 4, NAN)))
    for i in range(6):
        add(P_CODE[i], f"plant p[{i}]=-1", plant(lib, S, TAU, with_(P, i, -1.0)))
    add("ERR_ARG", "plant s=NULL", plant(lib, None, TAU, P))
    add("ERR_ARG", "plant tau=NULL", plant(lib, S, None, P))
    add("ERR_ARG", "plant p=NULL", plant(lib, S, TAU, None))
    add("ERR_ARG", "plant s_dot=NULL", plant(lib, S, TAU, P, null_out=True))
    add("ERR_NONFINITE_RESULT", "plant u=v=r=big", plant(lib, S[:3] + [big, big, big], TAU, P))
    # ---- auvpolar_rk4_step (in place)
    for name, law in sorted(LAWS.items()):
        add("ERR_NONFINITE_INPUT", f"rk4_step {name} s[3]=nan", rk4(lib, law, with_(S, 3, NAN), P, K, 0.2, 0.01))
        add("ERR_NONFINITE_INPUT", f"rk4_step {name} dt=inf", rk4(lib, law, S, P, K, 0.2, INF))
        add("ERR_NONFINITE_INPUT", f"rk4_step {name} dt=nan", rk4(lib, law, S, P, K, 0.2, NAN))
        add("ERR_NONFINITE_INPUT", f"rk4_step {name} k[1]=inf", rk4(lib, law, S, P, with_(K, 1, INF), 0.2, 0.01))
        add(P_CODE[2], f"rk4_step {name} p[2]=0", rk4(lib, law, S, with_(P, 2, 0.0), K, 0.2, 0.01))
        add(K_CODE[3], f"rk4_step {name} k[3]=0", rk4(lib, law, S, P, with_(K, 3, 0.0), 0.2, 0.01))
        for dt in (0.0, -1e-3):
            add("ERR_STEP", f"rk4_step {name} dt={dt}", rk4(lib, law, S, P, K, 0.2, dt))
        add("ERR_ARG", f"rk4_step {name} s=NULL", rk4(lib, law, None, P, K, 0.2, 0.01))
        add("ERR_ARG", f"rk4_step {name} p=NULL", rk4(lib, law, S, None, K, 0.2, 0.01))
        add("ERR_ARG", f"rk4_step {name} k=NULL", rk4(lib, law, S, P, None, 0.2, 0.01))
        huge = float(np.finfo(lib.real).max) / 10
        add("ERR_NONFINITE_RESULT", f"rk4_step {name} dt={huge:g}", rk4(lib, law, S, P, K, 0.2, huge))
    add("ERR_NONFINITE_INPUT", "rk4_step cartesian psi_d=nan", rk4(lib, LAWS["cartesian"], S, P, K, NAN, 0.01))
    add("ERR_PSI_D_RANGE", "rk4_step cartesian psi_d=1e7", rk4(lib, LAWS["cartesian"], S, P, K, 1e7, 0.01))
    for name in ("paper", "corrected"):
        s_near = [e_min / 4, -e_min / 4] + S[2:]
        add("ERR_E_SMALL", f"rk4_step {name} e<E_MIN", rk4(lib, LAWS[name], s_near, P, K, 0.2, 0.01))
        add("ERR_E_SMALL", f"rk4_step {name} at the target", rk4(lib, LAWS[name], [0.0, 0.0] + S[2:], P, K, 0.2, 0.01))
    for law in (3, -1, 1000):
        add("ERR_LAW", f"rk4_step law={law}", rk4(lib, law, S, P, K, 0.2, 0.01))
    # ---- auvpolar_simulate (errors before the run)
    for label, code, kw in simulate_cases(lib):
        add(code, f"simulate {label}", Simulate(lib, **kw))
    return out


# ------------------------------------------------------------------ auvpolar_simulate
GOOD_OPT = dict(t_final=1.0, dt=1e-2, e_stop=1e-3, sample_dt=0.1, check_every=10, check_rtol=1e-6)


class Simulate:
    """auvpolar_simulate with a sentinel-filled samples buffer and result struct."""

    def __init__(self, lib, law=0, s0=S, p=P, k=K, psi_d=0.2, opt=None, rows=None, max_samples=None,
                 null=(), **opt_changes):
        o = dict(GOOD_OPT, **opt_changes) if opt is None else opt
        self.opt = clib.SimOptions(**o)
        need = int(lib.dll.auvpolar_max_samples(ctypes.byref(self.opt)))
        self.n_rows = rows if rows is not None else max(need, 1)
        self.samples = np.full((self.n_rows, 7), SENTINEL)
        self.res = clib.SimResult()
        ctypes.memset(ctypes.byref(self.res), 0xA5, ctypes.sizeof(self.res))
        res_before = bytes(self.res)
        arrays = {"s0": np.array(s0, dtype=lib.real), "p": np.array(p, dtype=lib.real),
                  "k": np.array(k, dtype=lib.real), "in": np.array([psi_d], dtype=lib.real)}
        ptr = lambda name: None if name in null else lib.ptr(arrays[name])
        self.rc = lib.dll.auvpolar_simulate(
            law, ptr("s0"), ptr("p"), ptr("k"), ptr("in"),
            None if "opt" in null else ctypes.byref(self.opt),
            None if "samples" in null else self.samples.ctypes.data_as(clib._R),
            self.n_rows if max_samples is None else max_samples,
            None if "res" in null else ctypes.byref(self.res))
        self.res_untouched = bytes(self.res) == res_before
        self.untouched = self.res_untouched and bool(np.all(self.samples == SENTINEL))


def simulate_cases(lib):
    e_min = E_MIN[_prec(lib)]
    need = int(lib.dll.auvpolar_max_samples(ctypes.byref(clib.SimOptions(**GOOD_OPT))))
    return [
        ("max_samples one short", "ERR_ARG", dict(rows=need, max_samples=need - 1)),
        ("samples=NULL", "ERR_ARG", dict(null=("samples",))),
        ("res=NULL", "ERR_ARG", dict(null=("res",))),
        ("opt=NULL", "ERR_ARG", dict(null=("opt",))),
        ("s0=NULL", "ERR_ARG", dict(null=("s0",))),
        ("check_every=-1", "ERR_ARG", dict(check_every=-1)),
        ("check_rtol=0 with checks", "ERR_ARG", dict(check_rtol=0.0)),
        ("t_final=0", "ERR_STEP", dict(t_final=0.0)),
        ("sample_dt=-1", "ERR_STEP", dict(sample_dt=-1.0)),
        ("dt=0", "ERR_STEP", dict(dt=0.0)),
        # more than AUVPOLAR_MAX_STEPS steps; in float 1e-50 also rounds to 0
        ("t_final/dt > AUVPOLAR_MAX_STEPS", "ERR_STEP", dict(t_final=1e6, dt=1e-4, rows=16, max_samples=16)),
        ("dt=1e-50", "ERR_STEP", dict(dt=1e-50)),
        ("dt > t_final", "ERR_STEP", dict(t_final=1.0, dt=2.0, check_every=0)),
        ("dt=1e300 > t_final", "ERR_STEP", dict(t_final=1.0, dt=1e300, check_every=0, rows=16, max_samples=16)),
        ("t_final/sample_dt > AUVPOLAR_MAX_ROWS", "ERR_ROWS", dict(sample_dt=1e-10, rows=16, max_samples=16)),
        ("t_final/sample_dt = inf", "ERR_ROWS",
         dict(t_final=1e300, dt=1e292, sample_dt=1e-300, rows=16, max_samples=16)),
        ("cartesian psi_d=1e7", "ERR_PSI_D_RANGE", dict(law=2, psi_d=1e7)),
        ("cartesian in=NULL", "ERR_ARG", dict(law=2, null=("in",))),
        ("t_final=nan", "ERR_NONFINITE_INPUT", dict(t_final=NAN)),
        ("e_stop=inf", "ERR_NONFINITE_INPUT", dict(e_stop=INF)),
        ("s0[0]=nan", "ERR_NONFINITE_INPUT", dict(s0=with_(S, 0, NAN))),
        ("m_v=0", P_CODE[1], dict(p=with_(P, 1, 0.0))),
        ("d_r=0", P_CODE[5], dict(p=with_(P, 5, 0.0))),
        ("k5=0", K_CODE[4], dict(k=with_(K, 4, 0.0))),
        ("paper e_stop<E_MIN", "ERR_E_SMALL", dict(law=0, e_stop=e_min / 2)),
        ("corrected s0 at the target", "ERR_E_SMALL", dict(law=1, s0=[0.0, 0.0] + S[2:])),
        ("law=3", "ERR_LAW", dict(law=3)),
        # the adaptive methods' options (issue 10); a zeroed rtol/atol is refused only by them
        ("method=99", "ERR_METHOD", dict(method=99)),
        ("method=-1", "ERR_METHOD", dict(method=-1)),
        ("dopri5 rtol=0", "ERR_RTOL", dict(method=1, rtol=0.0, atol=1e-12)),
        ("dopri5 rtol=1e-17", "ERR_RTOL", dict(method=1, rtol=1e-17, atol=1e-12)),
        ("dopri5 rtol=nan", "ERR_RTOL", dict(method=1, rtol=NAN, atol=1e-12)),
        ("dop853 atol=0", "ERR_ATOL", dict(method=2, rtol=1e-4, atol=0.0)),
        ("dop853 atol=inf", "ERR_ATOL", dict(method=2, rtol=1e-4, atol=INF)),
        ("rodas4 h0=-1", "ERR_H0", dict(method=3, rtol=1e-4, atol=1e-12, h0=-1.0)),
        ("auto h0 > t_final", "ERR_H0", dict(method=4, rtol=1e-4, atol=1e-12, h0=2.0)),
        ("max_steps=-1", "ERR_MAX_STEPS", dict(max_steps=-1)),
        ("auto max_steps > MAX_STEPS", "ERR_MAX_STEPS", dict(method=4, rtol=1e-4, atol=1e-12, max_steps=2_000_000_000)),
    ]


# ------------------------------------------------------------------ the tests
def test_header_codes():
    """The header's enum is the manifest's status list, and it names the codes the issue asks for:
    the generic ones and one per declared constraint, its message naming the field and the range."""
    header = {m[1]: int(m[2]) for m in re.finditer(rf"\b{MP}(OK|ERR_\w+)\s*=\s*(\d+)", HEADER)}
    assert header == CODES and CODES["OK"] == 0
    assert len(set(CODES.values())) == len(CODES)
    for name in ("ERR_NONFINITE_INPUT", "ERR_STEP", "ERR_E_SMALL", "ERR_LAW", "ERR_NONFINITE_RESULT",
                 "ERR_STIFF", "ERR_ARG", "ERR_ROWS", "ERR_PSI_D_RANGE", *P_CODE, *K_CODE):
        assert name in CODES
    messages = {st["name"].removeprefix(MP): st["message"] for st in MANIFEST["c"]["status"]}
    assert messages["ERR_M_V"] == "m_v: must be > 0" and messages["ERR_K3"] == "k3: must be > 0"
    assert messages["ERR_PSI_D_RANGE"].startswith("psi_d: must satisfy |psi_d| <= ")
    assert {m[1].lower(): int(m[2]) for m in re.finditer(rf"\b{MP}LAW_(\w+)\s*=\s*(\d+)", HEADER)} == LAWS
    assert E_MIN["double"] == 1e-12 and E_MIN["single"] == 1e-6


def test_every_error_code_is_produced(lib):
    # STIFF: test_stiff_corrected_section4; the adaptive run ends: tests/test_c_adaptive.py; RUNAWAY:
    # tests/test_truth_reference.py's diverging loop
    produced = {code for code, _, _ in cases(lib)} | {"ERR_STIFF", "ERR_UNDERFLOW", "ERR_MAX_STEPS_RUN", "ERR_RUNAWAY"}
    # issue 11's codes are the truth API's: tests/test_truth_hardening.py produces each of them
    truth = {name.removeprefix(MP) for name in (MANIFEST["c"].get("truth") or {}).get("status", {}).values()}
    assert produced == {n for n in CODES if n != "OK"} - truth


def test_errors_return_their_code_and_leave_outputs_untouched(lib):
    wrong = []
    for code, label, call in cases(lib):
        if call.rc != CODES[code]:
            wrong.append(f"{label}: returned {call.rc}, expected {code} ({CODES[code]})")
        elif not call.untouched:
            wrong.append(f"{label}: returned {code} but wrote its output")
    assert not wrong, f"[{_prec(lib)}]\n" + "\n".join(wrong)


def test_good_inputs_succeed(lib):
    """The baseline inputs of the error cases are valid: each defect alone makes the error."""
    e_min = E_MIN[_prec(lib)]
    ok = [to_polar(lib, S), tau_polar("paper")(lib, XI, P, K), tau_polar("corrected")(lib, XI, P, K),
          tau_cartesian(lib, S, P, K, 0.2), plant(lib, S, TAU, P),
          # the limit is inclusive: e = AUVPOLAR_E_MIN is evaluated
          tau_polar("paper")(lib, with_(XI, 0, e_min), P, K),
          # the Cartesian law has no e limit
          tau_cartesian(lib, [0.0, 0.0] + S[2:], P, K, 0.2)]
    ok += [rk4(lib, law, S, P, K, 0.2, 0.01) for law in LAWS.values()]
    ok.append(rk4(lib, LAWS["cartesian"], [0.0, 0.0] + S[2:], P, K, 0.2, 0.01))
    # psi_d is read by the Cartesian law only: the polar laws ignore a NaN there
    ok += [rk4(lib, LAWS[name], S, P, K, NAN, 0.01) for name in ("paper", "corrected")]
    for call in ok:
        assert call.rc == CODES["OK"] and not call.untouched and np.all(np.isfinite(call.output))
    sim = Simulate(lib)
    assert sim.rc == CODES["OK"] and sim.res.status == 0 and sim.res.n_samples == 11


def test_strerror(lib):
    names = {lib.strerror(c) for c in CODES.values()}
    assert len(names) == len(CODES) and "unknown status" not in names
    assert lib.strerror(99) == "unknown status" and lib.strerror(-1) == "unknown status"


def test_max_samples(lib):
    ms = lambda **kw: int(lib.dll.auvpolar_max_samples(ctypes.byref(clib.SimOptions(**dict(GOOD_OPT, **kw)))))
    assert ms() == 12       # 1.0 / 0.1 + 2
    assert ms(sample_dt=0.0) == 0 and ms(t_final=-1.0) == 0 and ms(sample_dt=NAN) == 0
    assert int(lib.dll.auvpolar_max_samples(None)) == 0


def test_stiff_corrected_section4(lib):
    """AUVPOLAR_ERR_STIFF: the corrected law on the Section 4 scenario, where the step-doubling
    estimate finds dt = 1e-3 too large near the target. The samples up to the stop are written,
    the rest of the buffer is untouched, and the result says where and why."""
    import sympy as sp
    s0 = [float(sp.N(v, 20)) for v in section4.initial_state()]
    sim = Simulate(lib, law=LAWS["corrected"], s0=s0, psi_d=0.0,
                   t_final=30.0, dt=1e-3, e_stop=max(1e-9, E_MIN[_prec(lib)]), sample_dt=0.01,
                   check_every=10, check_rtol=1e-6)
    assert sim.rc == CODES["ERR_STIFF"]
    r = sim.res
    assert r.status == CODES["ERR_STIFF"] and r.arrived == 0
    assert 0 < r.t_end < 30.0 and r.error_estimate > 1.0 and 0 < r.dt_needed < 1e-3
    n = r.n_samples
    assert 1 < n < sim.n_rows
    rows = sim.samples
    assert np.all(np.isfinite(rows[:n])) and np.all(rows[n:] == SENTINEL)
    assert (rows[n - 1, 0] == pytest.approx(r.t_end)
            and np.hypot(rows[n - 1, 1], rows[n - 1, 2]) == pytest.approx(r.e_end))


def test_nonfinite_result_from_simulate(lib):
    """AUVPOLAR_ERR_NONFINITE_RESULT from a run: an absurd step without error checks overflows;
    the first sample (the initial state) is kept and the result struct filled."""
    top = float(np.finfo(lib.real).max)
    sim = Simulate(lib, law=LAWS["paper"], dt=top / 10, t_final=top, sample_dt=top, check_every=0)
    assert sim.rc == CODES["ERR_NONFINITE_RESULT"] and sim.res.status == sim.rc
    assert sim.res.n_samples == 1 and sim.res.n_steps == 0
    np.testing.assert_array_equal(sim.samples[0, 1:], np.array(S, dtype=lib.real).astype(float))
