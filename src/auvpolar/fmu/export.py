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

from .. import __version__, atomic, clib, registry
from ..clib import cache_dir
from ..paths import generated_dir
from . import headers, model_description
from .variables import layout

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
            for f, obj in zip(lib_sources, objects):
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
    modelIdentifier. `scn` (a validated scenario.Scenario) gives the start values and the default
    experiment."""
    reg = registry.load()
    if law_id not in reg.law_ids:
        raise FmuError(f"law: unknown {law_id!r} (known: {', '.join(reg.law_ids)})")
    if fmi not in APIS:
        raise FmuError(f"fmi: must be one of {', '.join(VERSIONS)}, got {fmi!r}")
    api = APIS[fmi]
    law = reg.law(law_id)
    c = _c_block(reg, law)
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
