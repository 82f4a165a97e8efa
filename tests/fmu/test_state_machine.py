"""The FMI 2.0 Co-Simulation state machine, cell by cell (issue 33, item 4).

For every (state, function) pair of the standard's table (fmi2_cs_states.toml: FMI 2.0.x
section 4.2.4) a fresh MaizeLab instance is driven into the state, the function is called
with valid arguments, and: allowed -> not fmi2Error (OK, Warning or Discard as fits; an
unsupported function -> fmi2Error "not supported", as modelDescription's capability flags
say); not allowed -> fmi2Error, with a logged message naming the function and the state.

States: startEnd (no instance: NULL component), instantiated, initializationMode,
stepComplete, stepFailed (a communication step above max_substeps, discarded), terminated
(fmi2Terminate), error (an illegal call). stepInProgress needs an asynchronous step and
stepCanceled fmi2CancelStep in stepInProgress: neither exists (canRunAsynchronuously =
false); stepCanceled and fatal (a panic) are set directly in fmu/tests/state_table.rs.

Also here: fmi2Reset gives a run bit-identical to a fresh instance's.
"""

import pathlib
import tomllib
from ctypes import CDLL, byref, c_char_p, c_int, c_size_t

import numpy as np
import pytest
from fmpy.fmi2 import fmi2DoStepStatus, fmi2LastSuccessfulTime, fmi2PendingStatus, fmi2Terminated

from fmi_status import DISCARD, ERROR, FATAL, OK, WARNING, status_of  # noqa: F401

TABLE = tomllib.loads((pathlib.Path(__file__).parent / "fmi2_cs_states.toml").read_text())
STATES = TABLE["states"]
FUNCTIONS = TABLE["functions"]
UNSUPPORTED = TABLE["unsupported"]
# states a call sequence of this FMU reaches (see the module docstring)
REACHABLE = ["instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated", "error"]
SCENARIO = "axial_bar"
H = 1e-5  # one small communication step


def cell(function, state):
    return FUNCTIONS[function][STATES.index(state)]


def test_table_is_the_standards_shape():
    assert len(STATES) == 10
    assert all(len(row) == len(STATES) for row in FUNCTIONS.values()), "one character per state"
    assert len(FUNCTIONS) == 34, "the 34 functions of the Co-Simulation table"
    assert set("".join(FUNCTIONS.values())) <= set("x.123678")
    assert all(cell(f, "fatal") == "." for f in FUNCTIONS), "nothing is allowed in fatal"
    assert [f for f in FUNCTIONS if cell(f, "startEnd") != "."] == [
        "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate"]


def test_capability_flags_match_the_unsupported_list(md):
    cs = md.coSimulation
    assert md.coSimulation.canRunAsynchronuously is False
    declared = {
        "fmi2GetDirectionalDerivative": not cs.providesDirectionalDerivative,
        "fmi2SetRealInputDerivatives": not cs.canInterpolateInputs,
        "fmi2GetRealOutputDerivatives": (cs.maxOutputDerivativeOrder or 0) == 0,
    }
    assert {f for f, unsupported in declared.items() if unsupported} == set(UNSUPPORTED)
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate, "the FMU-state rows are tested as supported"


class Ctx:
    """A fresh instance driven into `state`, with an FMU state object and its bytes taken
    in state instantiated (arguments for the FMU-state functions)."""

    def __init__(self, make, vr, state):
        self.vr, self.state, self.t = vr, state, 0.0
        self.inst = inst = make()
        self.fmu_state = inst.getFMUstate()
        self.blob = inst.serializeFMUstate(self.fmu_state)
        if state == "instantiated":
            return
        inst.setupExperiment(startTime=0.0)
        inst.setString([vr["scenario"]], [SCENARIO])
        inst.enterInitializationMode()
        if state == "initializationMode":
            return
        inst.exitInitializationMode()
        inst.doStep(0.0, H)
        self.t = H
        if state == "stepFailed":
            assert status_of(inst.doStep, self.t, 1e3) == DISCARD  # above max_substeps
        elif state == "terminated":
            inst.terminate()
        elif state == "error":
            assert status_of(inst.enterInitializationMode) == ERROR
        else:
            assert state == "stepComplete"
        inst.messages.clear()


def calls(c):
    """fname -> call with valid arguments in state c.state (returns the status)."""
    i, vr, s = c.inst, c.vr, c.state
    settable_real = {"instantiated": "dt", "initializationMode": "input_1", "stepComplete": "input_1"}.get(s, "input_1")
    settable_int = {"instantiated": "seed", "initializationMode": "seed"}.get(s)  # no Integer input/tunable
    settable_str = {"instantiated": "overrides", "initializationMode": "overrides"}.get(s)
    val = {"dt": 0.0, "input_1": -1.0e-3}[settable_real]
    return {
        "fmi2SetDebugLogging": lambda: status_of(i.setDebugLogging, False, []),
        "fmi2SetupExperiment": lambda: status_of(i.setupExperiment, None, 0.0),
        "fmi2EnterInitializationMode": lambda: status_of(i.enterInitializationMode),
        "fmi2ExitInitializationMode": lambda: status_of(i.exitInitializationMode),
        "fmi2Terminate": lambda: status_of(i.terminate),
        "fmi2Reset": lambda: status_of(i.reset),
        "fmi2GetReal": lambda: status_of(i.getReal, [vr["probe_1"]]),
        "fmi2GetInteger": lambda: status_of(i.getInteger, [vr["contacts"]]),
        "fmi2GetBoolean": lambda: status_of(i.getBoolean, []),  # MaizeLab has no Boolean
        "fmi2GetString": lambda: status_of(i.getString, [vr["scenario_name"]]),
        "fmi2SetReal": lambda: status_of(i.setReal, [vr[settable_real]], [val]),
        "fmi2SetInteger": lambda: status_of(i.setInteger, [vr[settable_int]] if settable_int else [], [-1] if settable_int else []),
        "fmi2SetBoolean": lambda: status_of(i.setBoolean, [], []),
        "fmi2SetString": lambda: status_of(i.setString, [vr[settable_str]] if settable_str else [], [""] if settable_str else []),
        "fmi2GetFMUstate": lambda: status_of(i.getFMUstate),
        "fmi2SetFMUstate": lambda: status_of(i.setFMUstate, c.fmu_state),
        "fmi2FreeFMUstate": lambda: status_of(i.freeFMUstate, c.fmu_state),
        "fmi2SerializedFMUstateSize": lambda: status_of(
            i.slave.fmi2SerializedFMUstateSize, i.slave.component, c.fmu_state, byref(c_size_t())),
        "fmi2SerializeFMUstate": lambda: status_of(i.serializeFMUstate, c.fmu_state),
        "fmi2DeSerializeFMUstate": lambda: status_of(i.deSerializeFMUstate, c.blob),
        "fmi2GetDirectionalDerivative": lambda: status_of(i.getDirectionalDerivative, [vr["probe_1"]], [vr["input_1"]], [1.0]),
        "fmi2SetRealInputDerivatives": lambda: status_of(i.setRealInputDerivatives, [vr["input_1"]], [1], [0.0]),
        "fmi2GetRealOutputDerivatives": lambda: status_of(i.getRealOutputDerivatives, [vr["probe_1"]], [1]),
        "fmi2DoStep": lambda: status_of(i.doStep, c.t, H),
        "fmi2CancelStep": lambda: status_of(i.cancelStep),
        "fmi2GetStatus": lambda: status_of(i.getStatus, fmi2DoStepStatus),
        "fmi2GetRealStatus": lambda: status_of(i.getRealStatus, fmi2LastSuccessfulTime),
        "fmi2GetIntegerStatus": lambda: status_of(i.getIntegerStatus, fmi2DoStepStatus),
        "fmi2GetBooleanStatus": lambda: status_of(i.getBooleanStatus, fmi2Terminated),
        "fmi2GetStringStatus": lambda: status_of(i.getStringStatus, fmi2PendingStatus),
    }


# functions with an instance and a status, tested per state below
WITH_STATUS = [f for f in FUNCTIONS if f not in (
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate", "fmi2FreeInstance")]
# status functions for which the FMU has nothing to report: fmi2Discard (FMI 2.0 2.1.3)
NOTHING_TO_REPORT = {"fmi2GetIntegerStatus", "fmi2GetStringStatus"}


@pytest.mark.parametrize("state", REACHABLE)
@pytest.mark.parametrize("function", WITH_STATUS)
def test_every_function_in_every_state(function, state, make, vr):
    c = Ctx(make, vr, state)
    status = calls(c)[function]()
    allowed = cell(function, state) != "."
    name = f"{function} in {state}"
    if not allowed:
        assert status == ERROR, f"{name}: not allowed by the table, but returned {status}"
        assert c.inst.logged(function, "illegal call sequence", f"not allowed in state {state}", status=ERROR), \
            (name, c.inst.messages)
    elif function in UNSUPPORTED:
        assert status == ERROR, f"{name}: unsupported ({UNSUPPORTED[function]}), but returned {status}"
        assert c.inst.logged(function, "not supported", status=ERROR), (name, c.inst.messages)
        assert not c.inst.logged("illegal call sequence"), (name, c.inst.messages)
    else:
        expected = (OK, DISCARD) if function in NOTHING_TO_REPORT else (OK, WARNING)
        assert status in expected, f"{name}: allowed by the table, but returned {status}: {c.inst.messages}"
        assert not c.inst.logged("illegal call sequence"), (name, c.inst.messages)


@pytest.mark.parametrize("state", REACHABLE)
def test_free_instance_and_a_second_instantiate_in_every_state(state, make, vr):
    # fmi2Instantiate is allowed in startEnd only: in any other state of one instance it
    # makes a new instance (in its own startEnd) and leaves the first one alone
    c = Ctx(make, vr, state)
    other = make()
    assert other.slave.component and other.slave.component != c.inst.slave.component
    other.setupExperiment(startTime=0.0)  # the new one is in state instantiated
    assert status_of(c.inst.setDebugLogging, False, []) == OK
    assert (status_of(c.inst.doStep, c.t, H) == OK) == (state == "stepComplete"), "the first one keeps its state"
    # fmi2FreeInstance is allowed in every reachable state: no message, nothing left
    c.inst.messages.clear()
    c.inst.free()
    assert not c.inst.logged("fmi2FreeInstance"), c.inst.messages


def test_start_end_without_an_instance(make, unzipdir):
    inst = make(instantiate=False)
    dll = CDLL(str(unzipdir / "binaries" / "linux64" / "MaizeLab.so"))  # own function objects, no argtypes
    dll.fmi2GetVersion.restype = dll.fmi2GetTypesPlatform.restype = c_char_p
    assert dll.fmi2GetVersion() == b"2.0" and dll.fmi2GetTypesPlatform() == b"default"
    # every other function of the table needs an instance: with a NULL component, fmi2Error
    # and no crash (the component is checked before any other argument is read)
    for f in WITH_STATUS:
        assert cell(f, "startEnd") == "."
        fn = getattr(dll, f)
        fn.restype = c_int
        assert fn(None, 0, 0, 0, 0, 0, 0) == ERROR, f
    dll.fmi2FreeInstance.restype = None
    dll.fmi2FreeInstance(None)  # nothing to free, no crash
    inst.slave.instantiate(callbacks=inst.callbacks)  # fmi2Instantiate: startEnd -> instantiated
    assert inst.slave.component
    inst.setupExperiment(startTime=0.0)


@pytest.mark.parametrize("state,setter,name,value", [
    ("instantiated", "setReal", "probe_1", 1.0),        # an output (condition 1)
    ("instantiated", "setReal", "duration", 1.0),       # a calculatedParameter
    ("instantiated", "setInteger", "contacts", 1),
    ("initializationMode", "setReal", "probe_1", 1.0),  # condition 3
    ("initializationMode", "setString", "scenario_name", "x"),
    ("stepComplete", "setReal", "dt", 1e-6),           # a fixed parameter (condition 6)
    ("stepComplete", "setInteger", "seed", 3),
    ("stepComplete", "setString", "scenario", "cantilever"),
])
def test_set_conditions_1_3_6_are_enforced(state, setter, name, value, make, vr):
    c = Ctx(make, vr, state)
    assert status_of(getattr(c.inst, setter), [vr[name]], [value]) == ERROR
    assert c.inst.logged(f"'{name}'", f"cannot be set in state {state}", status=ERROR), c.inst.messages


def test_get_in_initialization_mode_condition_2_and_the_documented_leniency(make, vr):
    c = Ctx(make, vr, "initializationMode")
    # condition 2: outputs and InitialUnknowns (calculatedParameters here)
    assert c.inst.getReal([vr["tool_force"], vr["duration"], vr["dt_used"]])
    # more than condition 2 (fmi2_cs_states.toml [lenient]): a parameter reads back
    assert c.inst.getString([vr["scenario"]]) == [SCENARIO.encode()]


# ------------------------------------------------------------------ fmi2Reset


def run_steps(inst, vr, md, scenario, n, h):
    inst.setupExperiment(startTime=0.0)
    inst.setString([vr["scenario"]], [scenario])
    inst.enterInitializationMode()
    inst.exitInitializationMode()
    reals = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    ints = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Integer"]
    out_r, out_i, t = [], [], 0.0
    for k in range(n):
        inst.doStep(t, h)
        t = (k + 1) * h
        out_r.append(inst.getReal(reals))
        out_i.append(inst.getInteger(ints))
    return np.array(out_r), np.array(out_i)


@pytest.mark.parametrize("scenario", ["hertz_impact", "tensile_break"])
def test_reset_returns_to_instantiated_and_reruns_bit_identically(scenario, make, vr, md):
    fresh = make()
    ref_r, ref_i = run_steps(fresh, vr, md, scenario, 15, 2e-6)
    assert np.any(ref_r != 0.0), "the run must do something"
    inst = make()
    # a different run first: other scenario, parameters, inputs, a state taken and kept
    run_steps(inst, vr, md, "cantilever", 5, 1e-3)
    inst.setReal([vr["input_1"]], [-5e-3])
    kept = inst.getFMUstate()
    inst.terminate()
    assert status_of(inst.reset) == OK
    # back in instantiated: the table's instantiated row holds
    assert status_of(inst.doStep, 0.0, 1e-3) == ERROR and inst.logged("not allowed in state instantiated")
    inst.reset()
    got_r, got_i = run_steps(inst, vr, md, scenario, 15, 2e-6)
    assert np.array_equal(got_r.view(np.uint64), ref_r.view(np.uint64)), "outputs after fmi2Reset differ from a fresh run"
    assert np.array_equal(got_i, ref_i)
    assert status_of(inst.freeFMUstate, kept) == OK  # a state taken before fmi2Reset stays the instance's
