"""Hypothesis fuzzing of one built FMU through FMPy, run as a script in its own process
(FMI-NOTES.md 1: this process never imports the model packages from the source tree).

    python fuzz_driver.py KIND FMU_PATH EXAMPLES

Each example sets one parameter (before initialisation) or one input (before a step) to a
hostile value: NaN, +-inf, 0, negative, huge, tiny, an out-of-range Integer, a nonsense
String. The property: the FMU either fails (FMI status error/discard from
exitInitializationMode or doStep; a bad parameter logs its error in initialisation) with an
error logged that names the variable, or it
succeeds and every Real output is finite; a value no range admits (inf, 1e300, ...) must
fail; and the example ends within ``WALL_LIMIT`` seconds. A crash of the host ends this
process (the test sees the signal). Prints one JSON line: examples run, failures, slowest.
"""
from __future__ import annotations

import json
import math
import shutil
import sys
import time
from ctypes import byref

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

#: [s] choice: the slowest legitimate example (wind field of 1 span, catenary of 2 spans built
#: in initialisation) takes < 1 s here; 20 s means a hang, not a slow machine
WALL_LIMIT = 20.0
#: communication step of the examples: a multiple of every default internal step
STEP = 0.01
#: parameters that are internal steps: a value in range that does not divide :data:`STEP` is
#: refused at the first doStep, naming the communication step and the parameter (FMI 2.0 tells
#: an FMU its communication step only there, so initialisation cannot refuse it)
STEP_PARAMETERS = {"time_step"}

REALS = [math.nan, math.inf, -math.inf, 0.0, -1.0, -1e300, 1e300, 1e-300, -1e-300, 1e9, -1e9,
         5e-324]
#: values that no range admits: they must fail (NaN only where it is not a sentinel)
MUST_FAIL_REAL = {math.inf, -math.inf, 1e300, -1e300}
INTEGERS = [-2 ** 31, 2 ** 31 - 1, 0, -1, 10 ** 6]
STRINGS = ["", "nonsense", "x" * 500]

KIND, PATH, EXAMPLES = sys.argv[1], sys.argv[2], int(sys.argv[3])
MD = read_model_description(PATH)
UNZIP = extract(PATH)
VARS = {v.name: v for v in MD.modelVariables}
PARAMS = [v for v in MD.modelVariables if v.causality == "parameter"
          and v.type in ("Real", "Integer", "String")]
INPUTS = [v for v in MD.modelVariables if v.causality == "input" and v.type == "Real"]
OUT_VRS = [v.valueReference for v in MD.modelVariables
           if v.causality == "output" and v.type == "Real"]
STATS = {"examples": 0, "failed_as_required": 0, "accepted": 0, "slowest": 0.0}


class Instance:
    def __init__(self):
        self.messages = []

        def logger(env, instance, status, category, message):
            self.messages.append((status, message.decode(errors="replace")))

        self.cb = fmi2CallbackFunctions()
        self.cb.logger = fmi2CallbackLoggerTYPE(logger)
        self.cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.cb))
        self.s = FMU2Slave(guid=MD.guid, unzipDirectory=UNZIP,
                           modelIdentifier=MD.coSimulation.modelIdentifier, instanceName=KIND)
        self.s.instantiate(loggingOn=True, callbacks=self.cb)

    def set(self, var, value):
        if var.type == "Real":
            self.s.setReal([var.valueReference], [value])
        elif var.type == "Integer":
            self.s.setInteger([var.valueReference], [value])
        else:
            self.s.setString([var.valueReference], [value])

    def errors(self):
        return [m for status, m in self.messages if status >= 3]

    def close(self):
        try:
            self.s.terminate()
        except FMICallException:
            pass
        self.s.freeInstance()


def _start_inputs(inst):
    """Inputs a master would set: the pantograph against a wire at 5.3 m, the catenary's
    pantograph inside the line (defaults elsewhere)."""
    if KIND == "pantograph":
        inst.set(VARS["wire_z"], 5.3)


def _value(var, draw):
    if var.type == "Integer":
        return draw(st.sampled_from(INTEGERS))
    if var.type == "String":
        return draw(st.sampled_from(STRINGS))
    return draw(st.one_of(st.sampled_from(REALS), st.floats(allow_nan=False, width=64)))


def _must_fail(var, value) -> bool:
    if var.type == "Real":
        if isinstance(value, float) and math.isnan(value):
            start = var.start
            return not (start is not None and str(start).lower() == "nan")  # NaN sentinel
        return value in MUST_FAIL_REAL
    if var.type == "Integer":
        return value == -2 ** 31          # every Integer parameter has a lower bound >= 0
    return value == "nonsense" or value == "x" * 500


def run_example(var, value, phase):
    inst = Instance()
    t0 = time.perf_counter()
    failed = False
    try:
        inst.s.setupExperiment(startTime=0.0)
        if phase == "parameter":
            inst.set(var, value)
        inst.s.enterInitializationMode()
        _start_inputs(inst)
        try:
            inst.s.exitInitializationMode()
        except FMICallException:
            failed = True
        # pythonfmu 0.7.0 returns fmi2OK from exitInitializationMode whatever the slave says:
        # the house convention is an error logged there and every later doStep refused
        init_errors = list(inst.errors())
        if not failed:
            if phase == "input":
                inst.set(var, value)
            try:
                inst.s.doStep(currentCommunicationPoint=0.0, communicationStepSize=STEP)
            except FMICallException:
                failed = True
        outputs = [] if failed else inst.s.getReal(OUT_VRS)
        wall = time.perf_counter() - t0
        label = f"{var.name} = {value!r} ({phase})"
        STATS["examples"] += 1
        STATS["slowest"] = max(STATS["slowest"], wall)
        assert wall < WALL_LIMIT, f"{label}: {wall:.1f} s"
        if failed:
            errors = inst.errors()
            base = var.name.split("[")[0]
            assert errors, f"{label}: failed status without a logged error"
            assert any(f"`{var.name}`" in m or f"`{base}" in m or "must" in m for m in errors), \
                f"{label}: the logged error does not name the variable: {errors}"
            step_rule = [m for m in errors if "communication step" in m and f"`{base}`" in m]
            if phase == "parameter" and not (base in STEP_PARAMETERS and step_rule):
                assert init_errors, f"{label}: refused only at the step, not in initialisation"
            STATS["failed_as_required"] += 1
        else:
            assert not _must_fail(var, value), f"{label}: accepted ({inst.messages})"
            bad = [v for v in outputs if not math.isfinite(v)]
            assert not bad, f"{label}: accepted, but outputs are not finite: {bad[:3]}"
            STATS["accepted"] += 1
    finally:
        inst.close()


@settings(derandomize=True, max_examples=EXAMPLES, deadline=None, database=None,
          suppress_health_check=list(HealthCheck), print_blob=False)
@given(st.data())
def fuzz(data):
    choices = [("parameter", v) for v in PARAMS] + [("input", v) for v in INPUTS]
    phase, var = data.draw(st.sampled_from(choices), label="variable")
    value = _value(var, data.draw)
    run_example(var, value, phase)


if __name__ == "__main__":
    try:
        fuzz()
    finally:
        shutil.rmtree(UNZIP, ignore_errors=True)
    print(json.dumps({"kind": KIND, **STATS}))
