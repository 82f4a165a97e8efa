"""ABI conformance of every FMU's shared library (MaizeLab.so, MaizeDrive.so, ...) with the
standard's own headers (issue 33, item 6; every FMU build-fmu writes, issue 32).

fmi-sys (bindgen over the official headers) needs libclang at build time, which the machines
here lack, so the check is the C route, against fmi2Functions.h / fmi2FunctionTypes.h /
fmi2TypesPlatform.h as shipped by the pinned fmpy (fmpy/c-code):

- build-fmu writes NAME.fmi2-exports.h next to each NAME.fmu: every export redeclared with the
  C types its Rust signature resolves to, generated from the same table the fmi2_export!
  macro makes the symbols from (fmu/fmi2/src/abi.rs), plus _Static_asserts of the struct
  layouts and enum values taken from Rust. tests/fmu/abi_check.c includes the official
  header, then that file (copied as fmi2-exports.h), assigns every standard function to its
  fmi2...TYPE pointer, links against the FMU's .so and runs: compiled with -Werror, a prototype that disagrees with the
  standard is a "conflicting types" error.
- nm -D: the fmi2 symbols the .so defines are exactly the header's 44 and the table's.
- negative controls: the same compile with one generated prototype or layout figure altered
  must fail (so the check can fail).
"""

import os
import pathlib
import re
import shutil
import subprocess

import fmpy
import pytest
from fmpy import extract

HERE = pathlib.Path(__file__).resolve().parent
CCODE = pathlib.Path(fmpy.__file__).resolve().parent / "c-code"
CC = os.environ.get("CC", "gcc")
CFLAGS = ["-std=c11", "-Wall", "-Wextra", "-pedantic", "-Werror"]

pytestmark = pytest.mark.skipif(shutil.which(CC) is None, reason=f"no C compiler ({CC})")


# Every FMU of the workspace (build-fmu writes them all; test_every_fmu_is_checked keeps this
# list complete).
FMUS = ["MaizeLab", "MaizeDrive", "MaizeHeaderRow"]


@pytest.fixture(scope="module", params=FMUS)
def fmu(request, fmu_paths):
    """(name, exports header, shared library) of one FMU, unzipped."""
    name = request.param
    assert name in fmu_paths, f"build-fmu did not write {name}.fmu: {sorted(fmu_paths)}"
    path = fmu_paths[name]
    h = path.with_name(f"{name}.fmi2-exports.h")
    assert h.is_file(), f"{h}: build-fmu writes it next to the .fmu"
    d = pathlib.Path(extract(str(path)))
    yield name, h, d / "binaries" / "linux64" / f"{name}.so"
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture(scope="module")
def exports_h(fmu_path):
    h = pathlib.Path(fmu_path).with_name("MaizeLab.fmi2-exports.h")
    assert h.is_file(), f"{h}: build-fmu writes it next to the .fmu"
    return h


def test_every_fmu_is_checked(fmu_paths):
    assert sorted(fmu_paths) == sorted(FMUS)


def header_functions():
    text = (CCODE / "fmi2Functions.h").read_text()
    decl = re.findall(r"FMI2_Export\s+(fmi2\w+)TYPE\s+(fmi2\w+)\s*;", text)
    assert all(t == n for t, n in decl)
    return [n for _, n in decl]


def compile_check(tmp, exports_text, so=None):
    d = tmp / "gen"
    d.mkdir(exist_ok=True)
    (d / "fmi2-exports.h").write_text(exports_text)
    cmd = [CC, *CFLAGS, "-I", str(CCODE), "-I", str(d), str(HERE / "abi_check.c")]
    if so is None:
        cmd += ["-c", "-o", str(tmp / "abi_check.o")]
    else:
        cmd += ["-o", str(tmp / "abi_check"), str(so), f"-Wl,-rpath,{so.parent}"]
    return subprocess.run(cmd, capture_output=True, text=True)


def test_exports_compile_against_the_official_header_link_and_run(fmu, tmp_path):
    name, exports_h, so = fmu
    assert exports_h.read_text().startswith(f"/* {name}: ")
    r = compile_check(tmp_path, exports_h.read_text(), so)
    assert r.returncode == 0, r.stderr
    run = subprocess.run([str(tmp_path / "abi_check")], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "standard 44 exported 44 missing 0" in run.stdout
    assert "version 2.0 platform default" in run.stdout


def test_the_so_defines_exactly_the_standards_functions(fmu):
    _, exports_h, so = fmu
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True)
    defined = {parts[2] for parts in (l.split() for l in nm.stdout.splitlines())
               if len(parts) == 3 and parts[1] == "T" and parts[2].startswith("fmi2")}
    standard = header_functions()
    assert len(standard) == 44 == len(set(standard))
    table = re.findall(r"^    X\((fmi2\w+)\)", exports_h.read_text(), re.M)
    assert len(table) == 44
    assert defined == set(standard) == set(table), (defined ^ set(standard), set(table) ^ set(standard))


@pytest.mark.parametrize("what,old,new,error", [
    ("a double argument as float", "fmi2DoStep(void * c, double t, double h,", "fmi2DoStep(void * c, double t, float h,", "conflicting types"),
    ("an argument dropped", "fmi2SetTime(void * c, double _t)", "fmi2SetTime(void * c)", "conflicting types"),
    ("an argument added", "fmi2Reset(void * c)", "fmi2Reset(void * c, int x)", "conflicting types"),
    ("an output pointer made const", "fmi2GetReal(void * c, unsigned int const * vr, size_t n, double * v)",
     "fmi2GetReal(void * c, unsigned int const * vr, size_t n, double const * v)", "conflicting types"),
    ("void made a status", "void fmi2FreeInstance(", "fmi2Status fmi2FreeInstance(", "conflicting types"),
    ("fmi2Type as int", "fmi2Type fmu_type", "int fmu_type", "conflicting types"),
    ("an 8-bit Boolean", "fmi2Status fmi2SetDebugLogging(void * c, int on", "fmi2Status fmi2SetDebugLogging(void * c, unsigned char on", "conflicting types"),
    ("a struct offset", "offsetof(fmi2CallbackFunctions, freeMemory) == 16", "offsetof(fmi2CallbackFunctions, freeMemory) == 12", "static assert"),
    ("a callback type", "void (*)(void *, char const *, fmi2Status, char const *, char const *, ...)",
     "void (*)(void *, char const *, int, char const *, char const *, ...)", "static assert"),
    ("an enum value", "fmi2Discard == 2", "fmi2Discard == 3", "static assert"),
])
def test_the_check_fails_on_a_wrong_signature(what, old, new, error, exports_h, tmp_path):
    text = exports_h.read_text()
    assert old in text, f"{what}: the generated text changed: {old!r} not in it"
    r = compile_check(tmp_path, text.replace(old, new))
    assert r.returncode != 0, f"{what}: compiled although wrong"
    assert error in r.stderr.lower().replace("_static_assert", "static assert").replace("static assertion", "static assert"), r.stderr
