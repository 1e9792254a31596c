"""The default backend is c when a C compiler is found (else casadi, said once); $CC is split as a shell
would and a compiler that cannot be run is named; the C cache honours XDG_CACHE_HOME.

Before: the default was casadi (CVODES, 48 times slower on the corrected law to 1e-6);
CC="gcc -O0" was taken as one program name ("cannot be run, install gcc") by export-fmu and ignored
by the c backend; the cache was ~/.cache/auvpolar whatever XDG_CACHE_HOME said."""
import os
import subprocess
import sys

from auvpolar import clib
from auvpolar import scenario as S


def simulate(tmp_path, env, *args):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "auvpolar", "simulate", "--t-final", "1", "--no-plots",
                           "--no-progress", "--out", str(out), *args],
                          capture_output=True, text=True, timeout=600, env={**os.environ, **env})
    return proc, out


def test_default_backend_is_c_with_a_compiler():
    assert clib.compiler_found()
    assert S.section4().backend == "c"
    assert S.section4(backend="casadi").backend == "casadi"


def test_without_a_compiler_the_default_is_casadi_said_once(tmp_path):
    proc, out = simulate(tmp_path, {"CC": str(tmp_path / "no-such-cc")}, "--law", "paper,corrected")
    assert proc.returncode == 0, proc.stderr
    assert "paper (casadi): horizon" in proc.stdout
    assert proc.stderr.count("warning: no C compiler found") == 1, proc.stderr


def test_cc_with_flags_builds_into_xdg_cache_home(tmp_path):
    env = {"CC": "gcc -O0", "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    env_no_auvpolar_cache = {k: v for k, v in os.environ.items() if k != "AUVPOLAR_CACHE"}
    proc = subprocess.run([sys.executable, "-m", "auvpolar", "simulate", "--backend", "c", "--t-final", "1",
                           "--no-plots", "--no-progress", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=600, env={**env_no_auvpolar_cache, **env})
    assert proc.returncode == 0, proc.stderr
    assert list((tmp_path / "xdg" / "auvpolar").glob("*/lib*.so")), "the library is built under XDG_CACHE_HOME"


def test_a_compiler_that_cannot_be_run_is_named(tmp_path):
    proc, out = simulate(tmp_path, {"CC": "nosuchcc -O0"}, "--backend", "c")
    assert proc.returncode == 1
    assert "the C compiler 'nosuchcc' cannot be run" in proc.stderr and "'nosuchcc -O0'" in proc.stderr
    assert not out.exists()


def test_compiler_argv(monkeypatch):
    monkeypatch.setenv("CC", "ccache gcc -O0")
    assert clib.compiler() == ["ccache", "gcc", "-O0"]
    assert clib.compiler("clang") == ["clang"]
    monkeypatch.setenv("CC", "")
    assert clib.compiler() == ["gcc"]


def test_cache_dir_order(monkeypatch, tmp_path):
    monkeypatch.delenv("AUVPOLAR_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert clib.cache_dir() == tmp_path / "auvpolar"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/dir")      # ignored, as the XDG specification says
    assert clib.cache_dir() == clib.Path.home() / ".cache" / "auvpolar"
    monkeypatch.setenv("AUVPOLAR_CACHE", str(tmp_path / "mine"))
    assert clib.cache_dir() == tmp_path / "mine"


def test_export_fmu_takes_cc_with_flags(tmp_path):
    env = {**os.environ, "CC": "gcc -O0", "AUVPOLAR_CACHE": str(tmp_path / "cache")}
    proc = subprocess.run([sys.executable, "-m", "auvpolar", "export-fmu", "--law", "paper", "--out",
                           str(tmp_path / "p.fmu")], capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "p.fmu").is_file()
