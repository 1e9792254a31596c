"""The tools outside Python that the tests use, each with the Debian package that brings it: the one
table of them, read by the tests and by .ci/run (which installs what this lists as missing).

In a test:
    @pytest.mark.needs("clang")                    # or pytestmark = pytest.mark.needs(...) for a module
    @pytest.mark.parametrize("cc", compilers("gcc", "clang"))   # each compiler a param that needs it
    path = require("qemu-aarch64")                 # inside a fixture or a test

A missing tool skips the test, with a reason naming the package to install; under CI=true it fails
instead, so CI never skips silently (conftest.py reads the `needs` marker).

    python3 tests/toolchains.py             # the Debian packages of the missing tools, one a line
                                            # (what CI installs: the bench extra's are left out)

This file imports no third-party module at its top: .ci/run runs it with the system python3 before
the venv exists.
"""
import functools
import glob
import importlib.util
import os
import platform
import shutil
import subprocess
import sys
from dataclasses import dataclass


@dataclass(frozen=True)
class Tool:
    package: str          # the Debian package that installs it
    why: str              # what the tests use it for
    file: str = ""        # a file whose presence is the tool (a library, headers); else `name` on PATH
    ci: bool = True       # False: only for the bench extra's peers, which CI does not install


def _clang_major():
    """clang's major version (its libFuzzer runtime is packaged per version), 14 (Debian 12's) when
    clang is absent."""
    clang = shutil.which("clang")
    if clang:
        out = subprocess.run([clang, "-dumpversion"], capture_output=True, text=True).stdout.strip()
        if out.split(".")[0].isdigit():
            return int(out.split(".")[0])
    return 14


TOOLS = {
    "gcc": Tool("gcc", "builds the generated C library (nearly every test)"),
    "make": Tool("make", "runs the generated C's Makefile and tests/fuzz/Makefile"),
    "clang": Tool("clang", "builds the library a second time (warning-free and bit-identical under both compilers)"),
    "libfuzzer": Tool(f"libclang-rt-{_clang_major()}-dev", "clang's libFuzzer runtime: the fuzz target of tests/fuzz",
                      file="{clang_resource}/lib/linux/libclang_rt.fuzzer-{machine}.a"),
    "arm-none-eabi-gcc": Tool("gcc-arm-none-eabi", "the Cortex-M4F cross-compile (tests/test_codegen_cross.py)"),
    "aarch64-linux-gnu-gcc": Tool("gcc-aarch64-linux-gnu", "builds the library for aarch64"),
    # only a Recommends of the cross compiler: an apt without recommends leaves it out
    "aarch64-libc": Tool("libc6-dev-arm64-cross", "the aarch64 C library (static libc.a) the aarch64 builds link",
                         file="/usr/aarch64-linux-gnu/lib/libc.a"),
    "qemu-aarch64": Tool("qemu-user", "runs the aarch64 builds on this host"),
    "nm": Tool("binutils", "lists a library's symbols (no heap, no stray exports)"),
    "readelf": Tool("binutils", "reads the FMU binaries' dependencies"),
    "ar": Tool("binutils", "archives the C library as a static library"),
    "eigen": Tool("libeigen3-dev", "Eigen's headers, for the SymForce peer's C++ (the bench extra)",
                  file="/usr/include/eigen3/Eigen/Core", ci=False),
    "g++": Tool("g++", "compiles the SymForce peer's C++ (the bench extra)", ci=False),
    "ensurepip": Tool("python3-venv", "python3 -m venv: make install's .venv and the packaging test's fresh venv"),
    "chromium": Tool("chromium", "loads report.html headless, offline (tests/test_html_report.py)"),
    "chromedriver": Tool("chromium-driver", "drives that chromium from selenium (tests/test_html_report.py)"),
}


def _in_ci():
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


@functools.cache
def _clang_resource():
    clang = shutil.which("clang")
    if clang is None:
        return None
    return subprocess.run([clang, "-print-resource-dir"], capture_output=True, text=True).stdout.strip() or None


def find(name):
    """The tool's path (an executable on PATH or its file), or None when it is missing."""
    tool = TOOLS[name]
    if name == "ensurepip":
        return sys.executable if importlib.util.find_spec("ensurepip") else None
    if not tool.file:
        return shutil.which(name)
    if "{clang_resource}" in tool.file:
        if _clang_resource() is None:
            return None
        pattern = tool.file.format(clang_resource=_clang_resource(), machine=platform.machine())
    else:
        pattern = tool.file
    hits = glob.glob(pattern)
    return hits[0] if hits else None


def missing_reason(name):
    tool = TOOLS[name]
    return f"needs {name}: apt-get install {tool.package} ({tool.why})"


def unavailable(reason):
    """Skip the calling test because the machine lacks something it needs; under CI=true, fail it."""
    import pytest
    if _in_ci():
        pytest.fail(f"{reason}; CI=true: a missing tool fails the test, it never skips", pytrace=False)
    pytest.skip(reason)


def require(name):
    """The tool's path; a missing one skips the calling test with the package to install, or fails
    it under CI=true."""
    found = find(name)
    if found is None:
        unavailable(missing_reason(name))
    return found


def compilers(*names):
    """Parameters for a `cc` argument: each compiler a pytest.param that needs it."""
    import pytest
    return [pytest.param(cc, marks=pytest.mark.needs(cc)) for cc in names]


def missing_packages():
    """The Debian packages of the missing tools that CI installs, each once, in the table's order."""
    return list(dict.fromkeys(t.package for name, t in TOOLS.items() if t.ci and find(name) is None))


if __name__ == "__main__":
    print("\n".join(missing_packages()))
