"""Build an FMI co-simulation FMU (2.0 or 3.0) of one law from the generated C (auvpolar export-fmu).

    from auvpolar.fmu import export
    export.build("paper", "closed-loop", "paper.fmu", scn)            # FMI 2.0
    export.build("paper", "closed-loop", "paper3.fmu", scn, fmi="3")  # FMI 3.0

The FMU holds modelDescription.xml, sources/ (the generated C the law needs, fmu_core.c, the
API's wrapper fmi<N>_cs.c, the fmu_sizes.h and fmu_model.h written here from the registry, and
the FMI headers), binaries/<platform>/<id>.so compiled here, and documentation/. Nothing at run
time but libc and libm. The guid is a hash of what went in (no timestamps), and so are the zip's
entries: the same inputs give the same bytes whenever the compiler gives the same binary.
"""
import hashlib
import html
import io
import os
import platform
import re
import subprocess
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from .. import __version__, atomic, clib, registry, scenario
from ..clib import cache_dir
from ..paths import generated_dir
from . import headers, model_description
from .variables import KINDS, SATURATION_FIELD, layout, saturation_settings

HERE = Path(__file__).resolve().parent
CORE = ("fmu_core.c", "fmu_core.h")
ZIP_TIME = (1980, 1, 1, 0, 0, 0)   # the zip format's earliest date: no build time in the FMU


@dataclass(frozen=True)
class Api:
    """What differs between the FMI versions on disk: the wrapper, the headers, the platform folder."""
    wrapper: str
    header_dir: str
    header_files: tuple
    platform: str            # binaries/<platform>/ for 64-bit x86 Linux
    tag: str                 # the modelica/fmi-standard tag the headers come from


APIS = {"2": Api("fmi2_cs.c", "fmi2", ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"), "linux64",
                 "v2.0.5"),
        "3": Api("fmi3_cs.c", "fmi3", ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
                 "x86_64-linux", "v3.0.2")}
VERSIONS = tuple(APIS)
PLATFORM = APIS["2"].platform


class FmuError(ValueError):
    """Bad input for an export: the message starts with the field (law, out, kind, ...)."""


class BuildError(RuntimeError):
    """The compiler refused the FMU's C (not the user's input)."""


class Unhonoured(FmuError):
    """Scenario settings the FMU cannot build in: `refused` holds (key, value, why) of each."""

    def __init__(self, refused):
        self.refused = refused
        super().__init__("scenario: the FMU cannot honour " + ("this setting" if len(refused) == 1 else
                         f"these {len(refused)} settings") + "; nothing written:\n" +
                         "\n".join(f"  {key} = {value!r}: {why}" for key, value, why in refused))


# Why the FMU refuses a scenario key set away from its default: one reason per kind of key, as
# (closed loop, controller). The keys it honours are those of honoured() below (a None is never
# shown: the closed loop honours its integration keys); every other key lands here.
_INTEGRATES_NOTHING = ("the controller FMU integrates no plant (its master does; a law's controller states take one "
                       "RK4 step per communication step); --kind closed-loop integrates")
_PLANT_OF_MASTER = "the controller FMU holds the law alone; the plant, and so this, is its master's"
WHY = {
    "tolerance": ("tolerance of the adaptive integrators; the closed loop is RK4 at the fixed step dt (the "
                  "step-doubling check's tolerance is check_rtol)", _INTEGRATES_NOTHING),
    "integration": (None, _INTEGRATES_NOTHING),
    "limits": ("judges the end of a `simulate` run (summary.json); an FMU reports no verdict",) * 2,
    "certify": ("the z3 budget of `make certify`; an FMU has none",) * 2,
    "hold": ("judges a campaign's station keeping (the hold after the arrival); an FMU reports no verdict",) * 2,
    "tau_rate_max": ("a rate limit acts on sampled control (f_c > 0), which the FMU does not run", _PLANT_OF_MASTER),
    "p_truth": ("a truth plant apart from the law's parameters: the closed-loop FMU's plant is the model at the "
                "parameters the law uses (set those instead)", _PLANT_OF_MASTER),
    "current": ("the closed-loop FMU's plant has no water current", _PLANT_OF_MASTER),
    "noise_sigma": ("the FMU's law reads the true state: no measurement noise is built in",
                    "the controller FMU's law reads the state its master gives it; add the noise there"),
    "saturation": ("the closed-loop FMU of a law with controller states steps the library's RK4 of x = (s, x_c), "
                   "which clips no force: it has no saturation limits (the controller FMU of the law has them)", None),
    "sampled": ("the FMU's law acts in every RK4 stage (continuous control): sampled control and its delay are "
                "not built in", "the master samples the controller FMU at its own communication step"),
}
_TRUTH_KIND = {"tau_rate_max": "tau_rate_max", "p_truth": "p_truth", "vc_x": "current", "vc_y": "current",
               "gm_tau": "current", "gm_sigma": "current", "noise_sigma": "noise_sigma", "f_c": "sampled",
               "delay": "sampled"}


def honoured(reg, kind, law=None):
    """The scenario keys an FMU of `kind` builds in: start values (parameters, gains, law inputs, the
    initial state), the default experiment (t_final, sample_dt), the saturation limits, the seed
    (which draws nothing without noise or a current) and, for the closed loop, its RK4 (dt, e_stop,
    check_every, check_rtol). backend must be c and (closed loop) method rk4: see refusals(). The
    closed loop of a `law` (registry Law) with controller states has no saturation limits."""
    ks = scenario.keys(reg)
    saturates = kind != "closed-loop" or law is None or not law.controller_states
    keys = {*ks.param_keys, *ks.gain_keys, *ks.input_keys, *ks.tables["initial"], "law", "t_final", "sample_dt",
            *(st["key"] for st in saturation_settings(reg) if saturates), *scenario.TRUTH_NEUTRAL_KEYS}
    if kind == "closed-loop":
        keys |= {"dt", "e_stop", "check_every", "check_rtol"}
    return keys


def refusals(reg, kind, scn, law=None):
    """(key, value, why) of every setting of `scn` the FMU of `kind` cannot honour: a key it does not
    build in, set away from its default; backend other than c; a closed loop's method other than rk4."""
    ks = scenario.keys(reg)
    closed = kind == "closed-loop"
    column = 0 if closed else 1
    out = []
    if scn.backend != "c":
        out.append(("backend", scn.backend, "the FMU is the generated C: set backend = \"c\""))
    if closed and scn.method != "rk4":
        out.append(("method", scn.method, "the closed-loop FMU integrates with the library's RK4 at the fixed step "
                                          "dt: set method = \"rk4\""))
    elif not closed and scn.method not in ("rk4", ks.defaults["method"]):
        out.append(("method", scn.method, _INTEGRATES_NOTHING))
    truth_kind = {st["key"]: _TRUTH_KIND.get(st["field"])
                  for st in (reg.c.get("truth") or {}).get("settings", ()) if st["field"] != SATURATION_FIELD}
    why_of = {**{k: "tolerance" for k in ("rtol", "atol")},
              **{k: "integration" for k in ("dt", "e_stop", "check_every", "check_rtol")},
              **{k: "limits" for k in ks.tables["limits"]}, **{k: "certify" for k in ks.tables["certify"]},
              **{k: "hold" for k in ("hold_radius", "hold_time")},
              **{k: v for k, v in truth_kind.items() if v},
              **{st["key"]: "saturation" for st in saturation_settings(reg)}}
    values = scn.values()
    keep = honoured(reg, kind, law or scn.law) | {"backend", "method"}
    for key in ks.table_of:
        if key in keep or key not in values or values[key] == ks.defaults.get(key):
            continue
        if key not in why_of:          # a key this table does not know yet: refused rather than dropped
            out.append((key, values[key], "export-fmu does not know how to build this key into an FMU"))
        else:
            out.append((key, values[key], WHY[why_of[key]][column]))
    return out


XC_IF = "#if FMU_NXC"


def without_controller_states(text):
    """`text` (fmu_core.c) without its `#if FMU_NXC` blocks, their `#else` branches kept: the source
    of an FMU of a law without controller states, the same bytes as before those blocks were
    written (unifdef of one macro, FMU_NXC = 0)."""
    out, stack = [], []          # stack: [is an FMU_NXC block, its lines kept] of each open #if
    for line in text.splitlines(keepends=True):
        word = line.strip().split(" ", 1)[0] if line.lstrip().startswith("#") else ""
        if line.rstrip() == XC_IF:
            stack.append([True, False])
            continue
        if word in ("#if", "#ifdef", "#ifndef"):
            stack.append([False, True])
        elif word in ("#else", "#elif", "#endif") and stack and stack[-1][0]:
            if word == "#elif":
                raise ValueError("an #elif in an FMU_NXC block")
            if word == "#else":
                stack[-1][1] = True
            else:
                stack.pop()
            continue
        elif word == "#endif":
            stack.pop()
            if all(keep for _, keep in stack):
                out.append(line)
            continue
        if all(keep for _, keep in (stack[:-1] if word in ("#if", "#ifdef", "#ifndef") else stack)):
            out.append(line)
    if stack:
        raise ValueError("an #if without its #endif")
    return "".join(out)


def _c_block(reg, law):
    c = reg.c
    folder = reg.folder / "c"
    if not c.get("generated", True) or not (folder / c.get("header", "")).is_file():
        raise FmuError(f"law: {law.id} has no C in {folder} (the spec's C was not generated"
                       + (f": {c['note']}" if c.get("note") else "") + ")")
    missing = [f for f in ("tau", "rk4_step") if not law.c_functions.get(f)]
    if missing or law.id not in c.get("laws", {}):
        raise FmuError(f"law: {law.id} has no C function {' or '.join(missing) or 'entry'} in spec.json: "
                       f"its C was not generated; run `auvpolar derive`")
    return c


def documentation(variables, model_id, law, kind, fmi):
    rows = "\n".join(f"<tr><td>{html.escape(v.name)}</td><td>{v.causality}</td><td>{v.variability}</td>"
                     f"<td>{html.escape(v.unit)}</td><td>{html.escape(v.description)}</td></tr>" for v in variables)
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{model_id}</title></head><body>
<h1>{model_id}</h1>
<p>The {html.escape(law.id)} law ({html.escape(law.description)}), FMI {fmi}.0 co-simulation, kind {kind}, written by
auvpolar export-fmu {__version__} from the generated C library (docs/fmu.md of auvpolar).</p>
<table><tr><th>name</th><th>causality</th><th>variability</th><th>unit</th><th>description</th></tr>
{rows}
</table>
<p>The FMI {fmi}.0 headers in sources/ ({", ".join(APIS[fmi].header_files)}) are those of the
Modelica Association's fmi-standard repository, tag {APIS[fmi].tag}, under the 2-clause BSD license in
LICENSE-fmi{fmi}-headers.txt beside this file.</p>
</body></html>
"""


def model_identifier(reg, law, kind):
    ident = re.sub(r"[^A-Za-z0-9_]", "_", f"{reg.c['prefix']}{law.id}_{kind}")
    return ident if re.match(r"^[A-Za-z_]", ident) else f"fmu_{ident}"


def _guid(parts):
    h = hashlib.sha256()
    for p in parts:
        h.update(len(p).to_bytes(8, "little") + p)
    d = h.hexdigest()
    return "{" + f"{d[:8]}-{d[8:12]}-{d[12:16]}-{d[16:20]}-{d[20:32]}" + "}"


def check_out(out):
    """Refuse an --out that cannot be written before any work: a folder, a missing or read-only parent."""
    out = Path(out)
    if out.is_dir():
        raise FmuError(f"out: {out} is a folder; give the FMU's file name, e.g. {out / 'law.fmu'}")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise FmuError(f"out: the folder {parent} does not exist")
    try:
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise FmuError(f"out: cannot write in {parent}: {exc.strerror or exc}") from None
    return out


def _objects(folder, lib_files, lib_sources, flags, cc):
    """The library's object files (the same for every law and kind of a folder), compiled once
    into the cache (clib.cache_dir(), keyed by a hash of the sources, headers, compiler and flags)."""
    h = hashlib.sha256(" ".join([*cc, *flags, "-fPIC", "-fvisibility=hidden"]).encode())
    for name in sorted(lib_files):
        h.update(name.encode() + (Path(folder) / name).read_bytes())
    cache = cache_dir() / "fmu-objects" / h.hexdigest()[:16]
    objects = [cache / f"{Path(f).stem}.o" for f in lib_sources]
    if not all(o.is_file() for o in objects):
        cache.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=cache) as tmp:   # same file system: the rename is atomic
            for f, obj in zip(lib_sources, objects, strict=True):
                _run([*cc, *flags, "-fPIC", "-fvisibility=hidden", "-I.", "-c", f, "-o", str(Path(tmp) / obj.name)],
                     folder)
                os.replace(Path(tmp) / obj.name, obj)
    return [str(o) for o in objects]


def _compile(folder, lib_files, lib_sources, own_sources, lib_name, flags, cc):
    objects = _objects(folder, lib_files, lib_sources, flags, cc)
    own = []
    for f in own_sources:            # fmu_core.c and the wrapper: they read this FMU's headers
        own.append(f"{Path(f).stem}.o")
        _run([*cc, *flags, "-fPIC", "-fvisibility=hidden", "-I.", "-c", f, "-o", own[-1]], folder)
    _run([*cc, "-shared", "-Wl,-z,defs", *own, *objects, "-lm", "-o", lib_name], folder)
    return (Path(folder) / lib_name).read_bytes()


def _run(cmd, cwd):
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd)
    except OSError as exc:
        raise BuildError(f"the C compiler {cmd[0]!r} cannot be run ({exc.strerror or exc}; CC = "
                         f"{os.environ.get('CC', '(unset)')!r}): install gcc (Debian: apt-get install gcc) or set "
                         f"CC to a C compiler and its flags") from None
    if proc.returncode != 0:
        raise BuildError(f"building the FMU failed:\n{' '.join(cmd)}\n{proc.stderr}")


def build(law_id, kind, out, scn, cc=None, fmi="2"):
    """Write the FMI `fmi` ("2" or "3") FMU of `law_id` of `kind` to `out` (atomically); returns its
    modelIdentifier. `scn` (a scenario.Scenario, checked here) gives the start values, the default
    experiment and the saturation limits; a setting the FMU cannot honour (refusals()) raises
    Unhonoured, an FmuError naming each one, before anything is built or written."""
    reg = registry.load()
    if law_id not in reg.law_ids:
        raise FmuError(f"law: unknown {law_id!r} (known: {', '.join(reg.law_ids)})")
    if fmi not in APIS:
        raise FmuError(f"fmi: must be one of {', '.join(VERSIONS)}, got {fmi!r}")
    api = APIS[fmi]
    law = reg.law(law_id)
    c = _c_block(reg, law)
    starts_at = [d.name for d in law.controller_states if d.initial_from is not None]
    if starts_at:       # the FMU's x_c0 are fixed parameters of their own, not the start's state
        raise FmuError(f"law: {law.id}'s controller states {', '.join(starts_at)} start at the vehicle's measured "
                       "start, which an FMU's fixed x_c0 parameters cannot follow: not exported")
    if kind not in KINDS:
        raise FmuError(f"kind: must be one of {', '.join(KINDS)}, got {kind!r}")
    scn = scenario.check(scn)        # the rules of the command line, however scn was built
    refused = refusals(reg, kind, scn, law)
    if refused:
        raise Unhonoured(refused)
    out = check_out(out)
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise FmuError(f"platform: export-fmu builds binaries/{api.platform} only, on x86_64 Linux "
                       f"(this is {platform.system()} {platform.machine()})")
    try:
        variables = layout(reg, law, kind, scn)
    except ValueError as exc:
        raise FmuError(str(exc)) from None
    model_id = model_identifier(reg, law, kind)
    gen_c = generated_dir() / "c"
    lib_sources = [s for s in c["sources"] if s != c.get("batch_source")]
    files = {n: (gen_c / n).read_bytes() for n in (*lib_sources, *c["headers"])}
    files.update({n: (HERE / api.header_dir / n).read_bytes() for n in api.header_files})
    files.update({n: (HERE / n).read_bytes() for n in (*CORE, api.wrapper)})
    if not law.controller_states:    # fmu_core.c as it was before laws had controller states
        files[CORE[0]] = without_controller_states(files[CORE[0]].decode()).encode()
    own_sources = [CORE[0], api.wrapper]
    c_files = [*lib_sources, *own_sources]
    write_md = model_description.WRITERS[fmi]
    # the guid: everything the FMU is made of but itself (spec, law, kind, sources, start values)
    try:
        draft = write_md(variables, model_id, "{}", law, kind, c_files, scn).encode()
    except ValueError as exc:
        raise FmuError(str(exc)) from None
    guid = _guid([(reg.folder / "spec.json").read_bytes(), law.id.encode(), kind.encode(), fmi.encode(), draft,
                  *(files[n] for n in sorted(files))])
    try:
        written = headers.model_headers(reg, law, kind, variables, guid, model_id)
    except headers.XiError as exc:
        raise FmuError(str(exc)) from None
    files.update({n: text.encode() for n, text in written.items()})
    if fmi == "3":
        files["buildDescription.xml"] = model_description.build_description3(model_id, c_files).encode()
    try:
        cc = clib.compiler(cc)       # $CC split as a shell would: CC="gcc -O0" is gcc with -O0
    except ValueError as exc:
        raise BuildError(str(exc)) from None
    with tempfile.TemporaryDirectory() as tmp:
        for name, data in files.items():
            (Path(tmp) / name).write_bytes(data)
        binary = _compile(tmp, [*lib_sources, *c["headers"]], lib_sources, own_sources, f"{model_id}.so",
                          list(c["flags"]["strict"]), cc)
    entries = {"modelDescription.xml": write_md(variables, model_id, guid, law, kind, c_files, scn).encode(),
               f"binaries/{api.platform}/{model_id}.so": binary,
               "documentation/index.html": documentation(variables, model_id, law, kind, fmi).encode(),
               f"documentation/LICENSE-fmi{fmi}-headers.txt": (HERE / api.header_dir / "LICENSE.txt").read_bytes(),
               **{f"sources/{n}": data for n, data in files.items()}}
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
            zf.writestr(info, entries[name])
    try:
        atomic.write_bytes(out, buf.getvalue())
    except OSError as exc:
        raise FmuError(f"out: cannot write {out}: {exc.strerror or exc}") from None
    return model_id
