"""The generated C library, built once into a cache folder and loaded with ctypes.

    lib = clib.load()                      # double precision, -O2
    lib = clib.load(single=True)           # <PREFIX>SINGLE (float)
    lib.simulate(law, s0, p, k, inputs, t_final=30, dt=1e-3, e_stop=1e-3, ...)

Everything about the library comes from the registry's "c" block (spec.json, docs/spec-api.md):
the function names (its prefix), the sources and headers, the compiler flags, the constants
(E_MIN, MAX_STEPS, MAX_ROWS, BLOCK, input bounds), the status codes (Status, an IntEnum) and each
law's enum value, gain count and inputs; nothing here is typed again. `inputs` is the law's extra
inputs in declared order (a sequence, a {name: value} mapping, or one number for a law with one
input; None for the spec's defaults): the C takes them as the array `in`.

The compiler is `cc` if given, else $CC split as a shell would (CC="gcc -O0" is gcc with -O0),
else gcc (compiler()). The cache folder is $AUVPOLAR_CACHE, else $XDG_CACHE_HOME/auvpolar, else
~/.cache/auvpolar (cache_dir(); docs/packaging.md). The cache key is a hash of the sources, the
compiler and the flags, so a `make derive` or a different flag set builds anew; a build never
happens in the generated folder itself.
"""
import ctypes
import enum
import hashlib
import os
import platform
import shlex
import shutil
import subprocess
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import registry
from .paths import generated_dir

INT_MAX = 2**31 - 1   # the range of the C int fields of <prefix>sim_options
# a law's extra inputs (CLib.law_inputs): a sequence in declared order, a {name: value} mapping, one number
# for a law with one input, or None for the spec's defaults
Inputs = Sequence[float] | Mapping[str, float] | float | np.ndarray | None


def _c() -> dict[str, Any]:
    """The manifest's "c" block, with a clear error when the folder has no C library."""
    c = registry.load().c
    folder = generated_dir() / "c"
    if not c.get("generated", True) or not (folder / c.get("header", "")).is_file():
        raise FileNotFoundError(f"no generated C library at {folder}: run `make derive`"
                                + (f" ({c['note']})" if c.get("note") else ""))
    return c


# The manifest's names for what used to be typed here: clib.STRICT, SOURCES, ... read when asked for.
_LAZY = {"STRICT": lambda c: tuple(c["flags"]["strict"]), "SIMD": lambda c: tuple(c["flags"]["simd"]),
         "NATIVE": lambda c: tuple(c["flags"]["native"]), "SOURCES": lambda c: tuple(c["sources"]),
         "HEADERS": lambda c: tuple(c["headers"]), "BATCH": lambda c: c["batch_source"],
         "BLOCK": lambda c: int(c["constants"]["BLOCK"])}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return _LAZY[name](_c())
    raise AttributeError(name)


def status() -> dict[str, int]:
    """{name without the prefix: value} of the manifest's status list: 'OK', 'ERR_STIFF', ..."""
    return {s: int(e.value) for s, e in _status_enum(_c()).__members__.items()}


def _status_enum(c: dict[str, Any]) -> Any:   # an IntEnum class (mypy types the functional API's result as a member)
    macro = c["prefix"].upper()
    return enum.IntEnum("Status", [(s["name"].removeprefix(macro), int(s["value"])) for s in c["status"]])


_CTYPES = {"double": ctypes.c_double, "int": ctypes.c_int, "long": ctypes.c_long}
_structs: dict[tuple[str, tuple[tuple[str, str], ...]], type[ctypes.Structure]] = {}


def _struct(key: str, name: str) -> type[ctypes.Structure]:
    """The ctypes layout of a C struct from spec.json's field list ("sim_options", "sim_result"),
    built once per layout: the header and this class come from the same list."""
    fields = tuple((f["name"], f["type"]) for f in _c()[key])
    if (key, fields) not in _structs:
        _structs[(key, fields)] = type(name, (ctypes.Structure,), {"_fields_": [(n, _CTYPES[t]) for n, t in fields]})
    return _structs[(key, fields)]


_LAZY["SimOptions"] = lambda c: _struct("sim_options", "SimOptions")
_LAZY["SimResult"] = lambda c: _struct("sim_result", "SimResult")


def methods() -> list[str]:
    """The integrators' names in enum order (spec.json's "c"."methods"): 'rk4', 'dopri5', ..."""
    return [m["id"] for m in _c()["methods"]]


class Schedule(ctypes.Structure):
    _fields_ = [("n_full", ctypes.c_long), ("n_steps", ctypes.c_long), ("n_instants", ctypes.c_long),
                ("max_rows", ctypes.c_long)]


def cache_dir() -> Path:
    """$AUVPOLAR_CACHE, else $XDG_CACHE_HOME/auvpolar, else ~/.cache/auvpolar (an empty or relative
    XDG_CACHE_HOME is ignored, as the XDG base directory specification says)."""
    if os.environ.get("AUVPOLAR_CACHE"):
        return Path(os.environ["AUVPOLAR_CACHE"])
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "auvpolar"


def compiler(cc: str | Sequence[str] | None = None) -> list[str]:
    """The compiler's argv: `cc` (a string split as a shell would, or a sequence), else $CC, else gcc.
    ValueError naming CC when it is empty or cannot be split."""
    where = "cc" if cc is not None else "CC"
    if cc is None:
        cc = os.environ.get("CC") or "gcc"
    if isinstance(cc, (list, tuple)):
        argv = [str(a) for a in cc]
    else:
        try:
            argv = shlex.split(str(cc))
        except ValueError as exc:
            raise ValueError(f"{where}: {cc!r} cannot be split into a command ({exc})") from None
    if not argv:
        raise ValueError(f"{where}: {cc!r} names no compiler")
    return argv


def compiler_found(cc: str | Sequence[str] | None = None) -> bool:
    """True when the compiler's program (compiler()[0]) is on PATH or is an executable path."""
    try:
        return shutil.which(compiler(cc)[0]) is not None
    except ValueError:
        return False


def _cpu() -> str:
    """What -march=native depends on, for the cache key: a library built for one CPU is not
    loaded on another."""
    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.machine()
    flags = next((line for line in info.splitlines() if line.startswith(("flags", "Features"))), "")
    return platform.machine() + flags


def single_flags(cc: str | Sequence[str] | None = None) -> list[str]:
    """The float build's flags; clang has no -fsingle-precision-constant (the manifest's single_gcc)."""
    flags = _c()["flags"]
    return list(flags["single"]) + ([] if "clang" in Path(compiler(cc)[0]).name else list(flags.get("single_gcc", ())))


def build(cc: str | Sequence[str] | None = None, flags: Sequence[str] | None = None, single: bool = False,
          extra_sources: Sequence[str | os.PathLike[str]] = (), out_dir: str | os.PathLike[str] | None = None,
          simd: Sequence[str] | None = None, extra_headers: Sequence[str | os.PathLike[str]] = ()) -> Path:
    """Compile the generated C (plus any extra sources) with `cc` (compiler(): default $CC, else gcc)
    into a shared library; return its path. `flags` (default: the manifest's strict flags) go to every file, `simd`
    (default: its simd + native flags) to the batch source only; `extra_headers`, what the extra
    sources include, are part of the cache key."""
    c = _c()
    src = generated_dir() / "c"
    cc = compiler(cc)
    flags = list(c["flags"]["strict"] if flags is None else flags) + (single_flags(cc) if single else [])
    simd = list(c["flags"]["simd"]) + list(c["flags"]["native"]) if simd is None else list(simd)
    files = [src / n for n in (*c["sources"], *c["headers"])] + [Path(p) for p in (*extra_sources, *extra_headers)]
    h = hashlib.sha256(" ".join([*cc, *flags, "|", *simd, "|", _cpu()]).encode())
    for f in files:
        h.update(f.name.encode() + f.read_bytes())
    out = Path(out_dir) if out_dir else cache_dir() / h.hexdigest()[:16]
    lib = out / f"lib{c['prefix'].rstrip('_')}.so"
    if lib.is_file():
        return lib
    out.mkdir(parents=True, exist_ok=True)
    sources = [src / n for n in c["sources"]] + [Path(p) for p in extra_sources]
    with tempfile.TemporaryDirectory(dir=out) as tmp:
        objects = []
        for i, c_file in enumerate(sources):
            obj = Path(tmp) / f"{i}_{c_file.stem}.o"
            own = simd if c_file.name == c["batch_source"] else []
            _run([*cc, *flags, *own, "-fPIC", "-I", str(src), "-c", str(c_file), "-o", str(obj)])
            objects.append(str(obj))
        tmp_lib = Path(tmp) / lib.name
        _run([*cc, *flags, "-shared", *objects, "-lm", "-o", str(tmp_lib)])
        shutil.move(str(tmp_lib), lib)   # atomic: a half-built library is never loaded
    return lib


def _run(cmd: Sequence[str]) -> None:
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as exc:       # the program itself: not found, not executable
        raise RuntimeError(f"the C compiler {cmd[0]!r} cannot be run: {exc.strerror or exc} (CC = "
                           f"{os.environ.get('CC', '(unset)')!r}; install gcc, or set CC to a C compiler and its "
                           f"flags, e.g. CC=\"gcc -O0\")") from None
    if proc.returncode != 0:
        raise RuntimeError(f"building the generated C failed:\n{' '.join(cmd)}\n{proc.stderr}")


_R = ctypes.POINTER(ctypes.c_double)
_F = ctypes.POINTER(ctypes.c_float)


@dataclass
class SimOutcome:
    status: int
    message: str
    arrived: bool
    t_end: float
    e_end: float
    n_steps: int
    error_estimate: float
    dt_needed: float
    samples: np.ndarray   # (n, 1 + n_s): t and the state
    method: str = "rk4"           # the method that took the last step (auto: what it picked)
    n_rejected: int = 0
    n_rhs: int = 0
    n_jac: int = 0
    t_arrival: float = -1.0       # the instant e = e_stop (-1: not arrived)
    t_switch: float = -1.0        # auto: when it switched to the Rosenbrock method (-1: never)


class CLib:
    """Typed wrappers over the C API; arrays in, arrays out, status codes as returned."""

    # the C functions (ctypes function pointers), set by _sig() as "_c_" + the name without the prefix
    _c_strerror: Any
    _c_to_polar: Any
    _c_plant: Any
    _c_rk4_step: Any
    _c_max_samples: Any
    _c_check_run: Any
    _c_schedule_of: Any
    _c_run_size: Any
    _c_run_start: Any
    _c_run_advance: Any
    _c_simulate: Any
    _c_simulate_batch: Any

    def __init__(self, path: str | os.PathLike[str], single: bool = False) -> None:
        reg = registry.load()
        c = _c()
        self.reg, self.c = reg, c
        self.path = Path(path)
        self.single = single
        self.real = np.float32 if single else np.float64
        self.dll = ctypes.CDLL(str(path))
        self.prefix = c["prefix"]
        self.macro = c["prefix"].upper()
        self.Status = _status_enum(c)
        self.codes = {name: int(v) for name, v in self.Status.__members__.items()}
        self.messages = {int(s["value"]): s for s in c["status"]}
        self.n_s, self.n_p, self.n_tau = len(reg.states), len(reg.params), len(reg.forces)
        R = _F if single else _R
        self._R, self._real_t = R, ctypes.c_float if single else ctypes.c_double
        self.SimOptions, self.SimResult = _struct("sim_options", "SimOptions"), _struct("sim_result", "SimResult")
        self.methods = [m["id"] for m in c["methods"]]
        opt, res = ctypes.POINTER(self.SimOptions), ctypes.POINTER(self.SimResult)
        self._sig("strerror", [ctypes.c_int], ctypes.c_char_p)
        if reg.polar_function:
            self._sig("to_polar", [R, R])
        self._sig("plant", [R, R, R, R])
        self._sig("rk4_step", [ctypes.c_int, R, R, R, R, self._real_t])
        self._sig("max_samples", [opt], ctypes.c_long)
        self._sig("check_run", [ctypes.c_int, R, R, R, R, opt])
        self._sig("schedule_of", [opt, ctypes.POINTER(Schedule)])
        self._sig("run_size", [], ctypes.c_ulong)
        self._sig("run_start", [ctypes.c_void_p, ctypes.c_int, R, R, R, R, opt, _R, ctypes.c_long])
        self._sig("run_advance", [ctypes.c_void_p, ctypes.c_long, res])
        self._sig("simulate", [ctypes.c_int, R, R, R, R, opt, _R, ctypes.c_long, res])
        self._sig("simulate_batch", [ctypes.c_int, ctypes.c_long, R, R, R, R, opt, R, _R, ctypes.POINTER(ctypes.c_int)])
        self._tau: dict[str, Any] = {}
        self._xc_dot: dict[str, Any] = {}
        for law in reg.laws:
            xc = [R] if law.controller_states else []   # a law with controller states reads x_c after s or xi
            fn = getattr(self.dll, self._c_name(law, "tau"))
            fn.argtypes = [R, *xc, R, R, *([self._real_t] * len(law.inputs)), R]
            fn.restype = ctypes.c_int
            self._tau[law.id] = fn
            if law.controller_states:
                fn = getattr(self.dll, self._c_name(law, "xc_dot"))
                fn.argtypes = [R, R, R, R, *([self._real_t] * len(law.inputs)), R]
                fn.restype = ctypes.c_int
                self._xc_dot[law.id] = fn
        # the statuses a run can end with; any other is an argument error
        self.run_ends = tuple(self.codes[n] for n in ("OK", "ERR_NONFINITE_RESULT", "ERR_STIFF", "ERR_UNDERFLOW",
                                                      "ERR_MAX_STEPS_RUN", "ERR_RUNAWAY"))

    def _sig(self, name: str, argtypes: list[Any], restype: Any = ctypes.c_int) -> None:
        fn = getattr(self.dll, self.prefix + name)
        fn.argtypes, fn.restype = argtypes, restype
        setattr(self, "_c_" + name, fn)

    def _c_name(self, law: registry.Law, kind: str) -> str:
        try:
            return law.c_functions[kind]
        except KeyError:
            raise ValueError(f"spec.json: the {law.id} law has no C function {kind!r} (c_functions): "
                             f"run `make derive`") from None

    def constant(self, name: str) -> float:
        """A constant of the manifest for this build: the _SINGLE variant in the float build."""
        consts = self.c["constants"]
        return float(consts.get(f"{name}_SINGLE", consts[name]) if self.single else consts[name])

    def law(self, law: str) -> registry.Law:
        """The registry's law of a name; ValueError naming law for anything else."""
        if isinstance(law, str) and law in self.reg.law_ids:
            return self.reg.law(law)
        raise ValueError(f"law: unknown {law!r} (known: {', '.join(self.reg.law_ids)})")

    def law_inputs(self, law: str | registry.Law, inputs: Any) -> np.ndarray | None:   # Any: told apart at run time
        """The law's inputs as the array `in` (None when it has none); ValueError naming the input."""
        law = self.law(law) if isinstance(law, str) else law
        names = law.input_names
        if inputs is None:                          # the spec's defaults
            missing = [d.name for d in law.inputs if d.default is None]
            if missing:
                raise ValueError(f"inputs: the {law.id} law needs {', '.join(missing)} (no default in the spec)")
            values = [d.default for d in law.inputs]
        elif not isinstance(inputs, Mapping) and np.ndim(inputs) == 1 and len(inputs) == 0:
            values = []
        elif isinstance(inputs, Mapping):
            unknown = set(inputs) - set(names)
            if unknown:
                raise ValueError(f"inputs: {', '.join(sorted(unknown))} not an input of the {law.id} law "
                                 f"(its inputs: {', '.join(names) or 'none'})")
            missing = [n for n in names if n not in inputs]
            if missing:
                raise ValueError(f"inputs: the {law.id} law needs {', '.join(missing)}")
            values = [inputs[n] for n in names]
        elif np.ndim(inputs) == 0:
            values = [inputs]
        else:
            values = list(inputs)
        if len(values) != len(names):
            raise ValueError(f"inputs: the {law.id} law takes {len(names)} ({', '.join(names) or 'none'}), "
                             f"got {len(values)}")
        return self.arr(values, len(names)) if names else None

    def why(self, rc: int, opt: ctypes.Structure, arrays: Mapping[str, Any] | None = None,
            inputs: np.ndarray | None = None) -> str:
        """What a refused run got wrong, by the name of the argument: the check that failed."""
        o, m = opt, self.macro
        name = {v: k for k, v in self.codes.items()}.get(rc, str(rc))
        entry = self.messages.get(rc, {})
        if name == "ERR_STEP":
            steps = o.t_final / o.dt if o.dt > 0 else float("inf")
            for bad, field in ((not o.t_final > 0, "t_final must be > 0"), (not o.dt > 0, "dt must be > 0"),
                               (not o.sample_dt > 0, "sample_dt must be > 0"),
                               (o.dt > o.t_final, "dt must be <= t_final"),
                               (steps > self.constant("MAX_STEPS"),
                                f"t_final / dt must be <= {m}MAX_STEPS = {self.constant('MAX_STEPS'):g}")):
                if bad:
                    return field
            return "dt is too small for the build's real type"
        if name == "ERR_ROWS":
            return f"t_final / sample_dt must be <= {m}MAX_ROWS = {self.constant('MAX_ROWS'):g}"
        if name == "ERR_NONFINITE_INPUT":
            values = dict(arrays or {}, t_final=o.t_final, dt=o.dt, e_stop=o.e_stop, sample_dt=o.sample_dt,
                          check_rtol=o.check_rtol, **({"in": inputs} if inputs is not None else {}))
            bad = [k for k, v in values.items() if not np.all(np.isfinite(np.asarray(v, dtype=self.real)))]
            return ", ".join(bad) + " must be finite" if bad else "an input must be finite"
        if name.startswith("ERR_E_SMALL"):
            return f"e_stop must be >= {m}E_MIN" if not o.e_stop >= self.constant("E_MIN") \
                else f"s0: e = hypot(x, y) must be >= {m}E_MIN"
        if name == "ERR_ARG":
            return "check_rtol must be > 0 when check_every > 0"
        if name == "ERR_METHOD":
            return f"method: must be one of {', '.join(self.methods)}"
        if name == "ERR_RTOL":
            return f"rtol: must be finite and in [{m}RTOL_MIN = {self.constant('RTOL_MIN'):g}, 1), got {o.rtol!r}"
        if name == "ERR_ATOL":
            return f"atol: must be finite and > 0, got {o.atol!r}"
        if name == "ERR_H0":
            return f"h0: must be finite and in [0, t_final], got {o.h0!r}"
        if name == "ERR_MAX_STEPS":
            return f"max_steps: must be in [0, {m}MAX_STEPS = {self.constant('MAX_STEPS'):g}], got {o.max_steps!r}"
        if name == "ERR_LAW":
            return "law: unknown"
        return entry.get("message", name)          # a declared constraint: the manifest names it ("m_v: must be > 0")

    def arr(self, values: Any, n: int) -> np.ndarray:
        a = np.ascontiguousarray(values, dtype=self.real)
        if a.shape != (n,):
            raise ValueError(f"expected {n} values, got shape {a.shape}")
        return a

    def ptr(self, a: np.ndarray | None) -> Any:
        return None if a is None else a.ctypes.data_as(self._R)

    def strerror(self, status: int) -> str:
        return self._c_strerror(status).decode()

    def _call(self, fn: Any, ins: Sequence[np.ndarray | None], n_out: int,
              scalars: Sequence[float] = ()) -> tuple[int, np.ndarray]:
        out = np.full(n_out, np.nan, dtype=self.real)
        rc = fn(*[self.ptr(a) for a in ins], *scalars, self.ptr(out))
        return rc, out

    def to_polar(self, s: Any) -> tuple[int, np.ndarray]:
        return self._call(self._c_to_polar, [self.arr(s, self.n_s)], 3)

    def n_x(self, law: str | registry.Law) -> int:
        """The width of the law's closed-loop state x = (s, x_c): n_s plus its controller states."""
        spec = self.law(law) if isinstance(law, str) else law
        return self.n_s + len(spec.controller_states)

    def tau(self, law: str, state: Any, p: Any, k: Any, inputs: Inputs = None,
            xc: Any = None) -> tuple[int, np.ndarray]:
        """The law's forces: `state` is its xi (the chart's coordinates and the velocities) or the state;
        xc its controller states (a law that has them; None: their initial values, a state that starts
        at the vehicle's (initial_from) taken from `state`, which must then be the state s)."""
        spec = self.law(law)
        n_x = len(spec.xi) if spec.xi is not None else self.n_s
        ins = self.law_inputs(spec, inputs)
        scalars = [] if ins is None else [float(x) for x in ins]
        if xc is None and any(d.initial_from is not None for d in spec.controller_states):
            if spec.xi is not None:
                raise ValueError(f"xc: the {spec.id} law's controller states start at the vehicle's state; "
                                 "pass xc with a state in its chart")
            xc = spec.x0(self.arr(state, n_x))[self.n_s:]
        xcs = [self.arr(spec.xc0 if xc is None else xc, len(spec.controller_states))] if spec.controller_states else []
        return self._call(self._tau[spec.id],
                          [self.arr(state, n_x), *xcs, self.arr(p, self.n_p), self.arr(k, len(spec.gains))],
                          self.n_tau, scalars)

    def xc_dot(self, law: str, s: Any, xc: Any, p: Any, k: Any, inputs: Inputs = None) -> tuple[int, np.ndarray]:
        """The rates of a law's controller states at (s, x_c); ValueError for a law without them."""
        spec = self.law(law)
        if not spec.controller_states:
            raise ValueError(f"law: the {spec.id} law has no controller states")
        ins = self.law_inputs(spec, inputs)
        scalars = [] if ins is None else [float(x) for x in ins]
        n_xc = len(spec.controller_states)
        return self._call(self._xc_dot[spec.id], [self.arr(s, self.n_s), self.arr(xc, n_xc), self.arr(p, self.n_p),
                                                  self.arr(k, len(spec.gains))], n_xc, scalars)

    def plant(self, s: Any, tau: Any, p: Any) -> tuple[int, np.ndarray]:
        return self._call(self._c_plant, [self.arr(s, self.n_s), self.arr(tau, self.n_tau), self.arr(p, self.n_p)],
                          self.n_s)

    def rk4_step(self, law: str, s: Any, p: Any, k: Any, inputs: Inputs = None,
                 dt: float | None = None) -> tuple[int, np.ndarray]:
        """Returns (status, new state); the input array is not modified. For a law with controller
        states, s is the closed loop's x = (s, x_c) (n_x(law) entries)."""
        spec = self.law(law)
        st = self.arr(s, self.n_x(spec)).copy()
        rc = self._c_rk4_step(spec.index, self.ptr(st), self.ptr(self.arr(p, self.n_p)),
                              self.ptr(self.arr(k, len(spec.gains))), self.ptr(self.law_inputs(spec, inputs)), dt)
        return rc, st

    def method_index(self, method: str) -> int:
        """The C enum value of an integrator's name; ValueError naming method for anything else."""
        if method not in self.methods:
            raise ValueError(f"method: unknown {method!r} (one of {', '.join(self.methods)})")
        return self.methods.index(method)

    def options(self, t_final: float, dt: float, e_stop: float, sample_dt: float, check_every: int,
                check_rtol: float, method: str = "rk4", rtol: float = 1e-10, atol: float | None = None,
                h0: float = 0.0, max_steps: int = 0) -> ctypes.Structure:
        """SimOptions, refusing what ctypes would silently wrap: check_every must fit the C int,
        max_steps the C long. atol None: 1e-9 e_stop (as the scenario's default)."""
        if isinstance(check_every, bool) or not isinstance(check_every, (int, np.integer)):
            raise ValueError(f"check_every: must be an integer in [0, {INT_MAX}], got {check_every!r}")
        if not 0 <= int(check_every) <= INT_MAX:
            raise ValueError(f"check_every: {check_every} is outside [0, {INT_MAX}] (the C int range it is passed as)")
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or not 0 <= max_steps <= INT_MAX:
            raise ValueError(f"max_steps: must be an integer in [0, {INT_MAX}], got {max_steps!r}")
        atol = 1e-9 * e_stop if atol is None else atol
        return self.SimOptions(t_final=t_final, dt=dt, e_stop=e_stop, sample_dt=sample_dt, check_every=int(check_every),
                               check_rtol=check_rtol, method=self.method_index(method), rtol=rtol, atol=atol, h0=h0,
                               max_steps=int(max_steps))

    def start(self, law: str, s0: Any, p: Any, k: Any, inputs: Inputs = None, *, t_final: float,
              dt: float | None = None, e_stop: float, sample_dt: float = 0.01, check_every: int = 10,
              check_rtol: float = 1e-6, method: str = "rk4", rtol: float = 1e-10, atol: float | None = None,
              h0: float = 0.0, max_steps: int = 0) -> "Run":
        """A resumable run (<prefix>run_start): advance it with .advance(); ValueError for bad arguments.
        dt is RK4's step (unused by the adaptive methods, which take rtol, atol, h0)."""
        if dt is None:
            if method == "rk4":
                raise ValueError("dt: the rk4 method needs its step dt")
            dt = t_final
        opt = self.options(t_final, dt, e_stop, sample_dt, check_every, check_rtol, method, rtol, atol, h0, max_steps)
        return Run(self, law, s0, p, k, inputs, opt)

    def simulate(self, law: str, s0: Any, p: Any, k: Any, inputs: Inputs = None, *, t_final: float,
                 dt: float | None = None, e_stop: float, sample_dt: float = 0.01, check_every: int = 10,
                 check_rtol: float = 1e-6, method: str = "rk4", rtol: float = 1e-10, atol: float | None = None,
                 h0: float = 0.0, max_steps: int = 0) -> SimOutcome:
        run = self.start(law, s0, p, k, inputs, t_final=t_final, dt=dt, e_stop=e_stop, sample_dt=sample_dt,
                         check_every=check_every, check_rtol=check_rtol, method=method, rtol=rtol, atol=atol,
                         h0=h0, max_steps=max_steps)
        while not run.finished:
            run.advance()
        return run.outcome()

    def simulate_batch(self, law: str, s0: Any, p: Any, k: Any, inputs: Inputs = None, *, t_final: float,
                       dt: float | None = None, e_stop: float, check_every: int = 10, check_rtol: float = 1e-6,
                       threads: int = 1, method: str = "rk4", rtol: float = 1e-10, atol: float | None = None,
                       h0: float = 0.0, max_steps: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """n trajectories (s0: n x n_x, the closed loop's x = (s, x_c); n_s for a law without controller
        states) in C, split over `threads` threads (ctypes releases the GIL).
        Returns (s_end n x n_x, t_end n, status n)."""
        from concurrent.futures import ThreadPoolExecutor

        spec = self.law(law)
        s0 = np.ascontiguousarray(s0, dtype=self.real)
        n_x = self.n_x(spec)
        if s0.ndim != 2 or s0.shape[1] != n_x:
            raise ValueError(f"s0 must be n x {n_x}, got shape {s0.shape}")
        n = s0.shape[0]
        s_end, t_end, status = np.empty_like(s0), np.empty(n), np.empty(n, dtype=np.intc)
        if dt is None:
            if method == "rk4":
                raise ValueError("dt: the rk4 method needs its step dt")
            dt = t_final
        opt = self.options(t_final, dt, e_stop, t_final, check_every, check_rtol, method, rtol, atol, h0, max_steps)
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
            raise ValueError(f"threads: must be an integer >= 1, got {threads!r}")
        p_, k_, in_ = self.arr(p, self.n_p), self.arr(k, len(spec.gains)), self.law_inputs(spec, inputs)
        # one chunk per thread, cut at whole blocks so no thread runs a half-empty block
        block = int(self.c["constants"]["BLOCK"])
        blocks = -(-n // block)
        bounds = np.minimum(np.linspace(0, blocks, threads + 1).astype(int) * block, n)

        def run(lo: int, hi: int) -> int:
            return self._c_simulate_batch(
                spec.index, hi - lo, self.ptr(s0[lo:]), self.ptr(p_), self.ptr(k_), self.ptr(in_), ctypes.byref(opt),
                self.ptr(s_end[lo:]), t_end[lo:].ctypes.data_as(_R),
                status[lo:].ctypes.data_as(ctypes.POINTER(ctypes.c_int)))

        with ThreadPoolExecutor(max_workers=threads) as pool:
            codes = list(pool.map(run, bounds[:-1], bounds[1:]))
        bad = [c for c in codes if c != 0]
        if bad:
            why = self.why(bad[0], opt, {"s0": s0, "p": p_, "k": k_}, in_)
            raise ValueError(f"{self.prefix}simulate_batch: {why} ({self.strerror(bad[0])}, status {bad[0]})")
        return s_end, t_end, status


class Run:
    """One <prefix>run in a buffer of <prefix>run_size() bytes, advanced in pieces of about
    `seconds` of work each, so that the caller can show progress and a Ctrl-C (raised between two
    calls into C) stops it within a piece. The samples so far are always consistent."""

    SECONDS = 0.2          # work per piece
    FIRST_STEPS = 20_000   # steps of the first piece, before the pace is measured

    def __init__(self, lib: CLib, law: str, s0: Any, p: Any, k: Any, inputs: Inputs, opt: ctypes.Structure) -> None:
        self.lib, self.opt = lib, opt
        spec = lib.law(law)
        n_x = lib.n_x(spec)       # x = (s, x_c) for a law with controller states
        arrays = {"s0": lib.arr(s0, n_x), "p": lib.arr(p, lib.n_p), "k": lib.arr(k, len(spec.gains))}
        in_ = lib.law_inputs(spec, inputs)
        args = (spec.index, *(lib.ptr(a) for a in arrays.values()), lib.ptr(in_))
        rc = lib._c_check_run(*args, ctypes.byref(opt))
        if rc != 0:
            why = lib.why(rc, opt, arrays, in_)
            raise ValueError(f"{lib.prefix}simulate: {why} ({lib.strerror(rc)}, status {rc})")
        self.schedule = Schedule()
        lib._c_schedule_of(ctypes.byref(opt), ctypes.byref(self.schedule))
        self.rows = np.zeros((self.schedule.max_rows, 1 + n_x))
        # doubles: 8-byte alignment, which is all the run struct needs
        self._state = np.zeros(-(-int(lib._c_run_size()) // 8), dtype=np.float64)
        self._keep = (arrays, in_)        # the C copies them; kept alive for the run's lifetime anyway
        rc = lib._c_run_start(self._state.ctypes.data, *args, ctypes.byref(opt), self.rows.ctypes.data_as(_R),
                              self.schedule.max_rows)
        if rc != 0:
            raise ValueError(f"{lib.prefix}run_start: {lib.strerror(rc)} (status {rc})")
        self.res = lib.SimResult()
        self.status = 0
        self._piece = self.FIRST_STEPS

    @property
    def finished(self) -> bool:
        return bool(self.res.finished)

    @property
    def t(self) -> float:
        return self.res.t_end

    def advance(self, max_steps: int | None = None) -> int:
        """One piece (max_steps, or about SECONDS of work); returns the run's status."""
        n = int(max_steps or self._piece)
        t0 = time.perf_counter()
        self.status = self.lib._c_run_advance(self._state.ctypes.data, n, ctypes.byref(self.res))
        if self.status not in self.lib.run_ends:
            raise ValueError(f"{self.lib.prefix}run_advance: {self.lib.strerror(self.status)} (status {self.status})")
        spent = time.perf_counter() - t0
        if max_steps is None and spent > 0:
            self._piece = int(min(max(n * self.SECONDS / spent, 1000), 1e8))
        return self.status

    def outcome(self) -> SimOutcome:
        r = self.res
        return SimOutcome(self.status, self.lib.strerror(self.status), bool(r.arrived), r.t_end, r.e_end, r.n_steps,
                          r.error_estimate, r.dt_needed, self.rows[: r.n_samples].copy(),
                          method=self.lib.methods[r.method_used], n_rejected=r.n_rejected, n_rhs=r.n_rhs,
                          n_jac=r.n_jac, t_arrival=r.t_arrival, t_switch=r.t_switch)


_loaded: dict[tuple[Any, ...], CLib] = {}


def load(single: bool = False, **build_args: Any) -> CLib:
    """The library of the generated folder (built once per folder, flags and precision)."""
    key = (str(generated_dir().resolve()), single, tuple(compiler(build_args.get("cc"))),
           tuple(sorted((k, tuple(v) if isinstance(v, (list, tuple)) else v) for k, v in build_args.items())))
    if key not in _loaded:
        _loaded[key] = CLib(build(single=single, **build_args), single=single)
    return _loaded[key]
