"""Fixtures of the FMU tests (MaizeLab, MaizeDrive, the co-simulation).

The FMUs are built once per session with the project's build command
(``cargo run -p maizedem-fmu --bin build-fmu --release -- out/fmu``, which builds every FMU of
the workspace; cargo honours CARGO_TARGET_DIR), unless MAIZELAB_FMU names an already built
MaizeLab.fmu (the other FMUs are then taken from the same directory).
"""

import os
import pathlib
import shutil
import subprocess
import tempfile
from ctypes import byref

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy import calloc, free
from fmpy.logging import addLoggerProxy

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = pathlib.Path(__file__).resolve().parent / "scenarios"


@pytest.fixture(scope="session")
def fmu_paths():
    """{modelIdentifier: path} of every FMU build-fmu wrote (MaizeLab is the last line)."""
    given = os.environ.get("MAIZELAB_FMU")
    if given:
        d = pathlib.Path(given).resolve().parent
        return {p.stem: p for p in sorted(d.glob("*.fmu"))}
    out = REPO / "out" / "fmu"
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "maizedem-fmu", "--bin", "build-fmu", "--", str(out)]
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, f"build-fmu failed:\n{r.stdout}\n{r.stderr}"
    paths = {}
    for line in r.stdout.strip().splitlines():
        path = pathlib.Path(line)
        if not path.is_absolute():
            path = REPO / path
        assert path.is_file(), path
        paths[path.stem] = path
    assert list(paths)[-1] == "MaizeLab", r.stdout
    return paths


@pytest.fixture(scope="session")
def fmu_path(fmu_paths):
    given = os.environ.get("MAIZELAB_FMU")
    return pathlib.Path(given).resolve() if given else fmu_paths["MaizeLab"]


@pytest.fixture(scope="session")
def md(fmu_path):
    return read_model_description(str(fmu_path))


def value_references(md):
    """{name: value reference} of a model description."""
    return {v.name: v.valueReference for v in md.modelVariables}


def extracted(path):
    """A fixture body: yields the FMU at `path` unzipped, removes the directory afterwards."""
    d = extract(str(path))
    yield pathlib.Path(d)
    shutil.rmtree(d, ignore_errors=True)


def instance_factory(md, unzipdir):
    """A fixture body: yields make(**kw) -> Instance of the unzipped FMU; frees every instance
    made (and not yet freed) afterwards."""
    made = []

    def f(**kw):
        inst = Instance(md, unzipdir, **kw)
        made.append(inst)
        return inst

    yield f
    for inst in made:
        if inst.slave.component and not inst.freed:
            inst.free()


@pytest.fixture(scope="session")
def vr(md):
    return value_references(md)


@pytest.fixture(scope="session")
def unzipdir(fmu_path):
    yield from extracted(fmu_path)


class Instance:
    """An FMU2Slave with a logger that records (status, category, message)."""

    def __init__(self, md, unzipdir, logging_on=False, guid=None, name="test", instantiate=True):
        self.messages = []
        self.freed = False

        def log(env, instance, status, category, message):
            self.messages.append((status, category.decode(), message.decode("utf-8", "replace")))

        self._log_fn = fmi2CallbackLoggerTYPE(log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._log_fn
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))
        self.slave = FMU2Slave(
            guid=guid or md.guid, unzipDirectory=str(unzipdir), modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        if instantiate:
            self.slave.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def __getattr__(self, name):
        return getattr(self.slave, name)

    def logged(self, *words, status=None):
        """Whether one message contains every word (and has the status, if given)."""
        return any(
            all(w in m for w in words) and (status is None or s == status) for s, _, m in self.messages
        )

    def free(self):
        if not self.freed:
            self.freed = True
            self.slave.freeInstance()


@pytest.fixture
def make(md, unzipdir):
    yield from instance_factory(md, unzipdir)


@pytest.fixture(scope="session")
def tmpdir_session():
    d = tempfile.mkdtemp(prefix="maizelab-test-")
    yield pathlib.Path(d)
    shutil.rmtree(d, ignore_errors=True)
