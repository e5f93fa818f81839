"""Shared fixtures: the FMUs are built once per test session into a temporary folder."""
from __future__ import annotations

import contextlib
import shutil
from pathlib import Path

import pytest

from ocsim.line.build import FMU_SOURCES, build_fmu

#: small build counts for FMU tests (the default 10 spans are exercised by the benchmarks
#: and the system tests); the wind FMU is also built with its defaults
TEST_COUNTS = {"spans": 2, "wind_points_per_span": 5, "droppers_per_span": 5, "pantographs": 1}


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def built_fmus(fmu_dir):
    """Lazily built FMUs: ``built_fmus("wind")`` -> path of WindField.fmu (test counts)."""
    cache = {}

    def get(kind: str, **counts) -> Path:
        key = (kind, tuple(sorted(counts.items())))
        if key not in cache:
            if not FMU_SOURCES[kind].available:
                pytest.fail(f"the {kind} FMU sources are missing")
            out = fmu_dir / f"{kind}_{len(cache)}"
            cache[key] = build_fmu(kind, out, {**TEST_COUNTS, **counts})
        return cache[key]

    return get


class FmuInstance:
    """An FMPy FMU2Slave with logging on and the messages collected (FMI-NOTES.md 5)."""

    def __init__(self, path: Path, name: str = "instance"):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.var = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []

        def logger(env, instance, status, category, message):
            self.messages.append((status, message.decode(errors="replace")))

        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy
        from ctypes import byref

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=name)
        self.slave.instantiate(loggingOn=True, callbacks=self.callbacks)

    def errors(self):
        return [m for s, m in self.messages if s >= 3]

    def init(self, start_time=0.0, **params):
        s = self.slave
        s.setupExperiment(startTime=start_time)
        self.set(**params)
        s.enterInitializationMode()
        s.exitInitializationMode()

    def set(self, **values):
        for name, value in values.items():
            v = self.var[name]
            if v.type == "Real":
                self.slave.setReal([v.valueReference], [float(value)])
            elif v.type == "Integer":
                self.slave.setInteger([v.valueReference], [int(value)])
            elif v.type == "Boolean":
                self.slave.setBoolean([v.valueReference], [bool(value)])
            else:
                self.slave.setString([v.valueReference], [str(value)])

    def get(self, names):
        return self.slave.getReal([self.vr[n] for n in names])

    def close(self):
        with contextlib.suppress(Exception):
            self.slave.terminate()
        self.slave.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


@pytest.fixture
def fmu_instance():
    made = []

    def make(path, name="instance"):
        inst = FmuInstance(path, name)
        made.append(inst)
        return inst

    yield make
    for inst in made:
        inst.close()


@pytest.fixture(scope="session")
def screenshots(tmp_path_factory) -> Path:
    """Where the page tests keep their screenshots (artefacts to look at): $OCSIM_SCREENSHOTS
    if set, else ``screenshots/`` in the session's temporary folder; each test prints the path
    of the PNG it wrote."""
    import os

    keep = os.environ.get("OCSIM_SCREENSHOTS")
    path = Path(keep) if keep else tmp_path_factory.getbasetemp() / "screenshots"
    path.mkdir(parents=True, exist_ok=True)
    return path
