"""fmpy tests of MaizeLab.fmu: validation, verification scenarios through simulate_fmu,
FMU state get/set and serialization, a second importer (C), and the bad-input cases.

Run: .venv/bin/python -m pytest tests/fmu   (builds the FMU first; see conftest.py)
"""

import math
import os
import pathlib
import struct
import subprocess
import zipfile
from ctypes import CDLL, c_double, c_int, c_void_p

import pytest
from fmpy import simulate_fmu
from fmpy.fmi2 import fmi2DoStepStatus, fmi2LastSuccessfulTime
from fmpy.validation import validate_fmu

SCENARIOS = pathlib.Path(__file__).resolve().parent / "scenarios"

from fmpy.fmi1 import FMICallException  # noqa: E402
from fmi_status import DISCARD, ERROR, FATAL, OK, WARNING, status_of  # noqa: E402,F401

VERIFICATION = [
    "cantilever",
    "cantilever_stubby",
    "axial_bar",
    "torsion_bar",
    "tensile_break",
    "hertz_impact",
    "incline",
    "rigid_rotation",
]

FMI2_FUNCTIONS = """fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate fmi2FreeInstance
fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode fmi2Terminate fmi2Reset fmi2GetReal
fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal fmi2SetInteger fmi2SetBoolean fmi2SetString
fmi2GetFMUstate fmi2SetFMUstate fmi2FreeFMUstate fmi2SerializedFMUstateSize fmi2SerializeFMUstate
fmi2DeSerializeFMUstate fmi2GetDirectionalDerivative fmi2EnterEventMode fmi2NewDiscreteStates
fmi2EnterContinuousTimeMode fmi2CompletedIntegratorStep fmi2SetTime fmi2SetContinuousStates fmi2GetDerivatives
fmi2GetEventIndicators fmi2GetContinuousStates fmi2GetNominalsOfContinuousStates fmi2SetRealInputDerivatives
fmi2GetRealOutputDerivatives fmi2DoStep fmi2CancelStep fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus
fmi2GetBooleanStatus fmi2GetStringStatus""".split()


def init(inst, vr, scenario=None, **params):
    inst.setupExperiment(startTime=0.0)
    if scenario is not None:
        inst.setString([vr["scenario"]], [scenario])
    for k, v in params.items():
        if isinstance(v, str):
            inst.setString([vr[k]], [v])
        elif isinstance(v, int):
            inst.setInteger([vr[k]], [v])
        else:
            inst.setReal([vr[k]], [v])
    inst.enterInitializationMode()
    inst.exitInitializationMode()


def outputs(md):
    return [v for v in md.modelVariables if v.causality == "output"]


def snapshot(inst, md):
    """Every output as exact bits."""
    reals = [v.valueReference for v in outputs(md) if v.type == "Real"]
    ints = [v.valueReference for v in outputs(md) if v.type == "Integer"]
    return [struct.pack("<d", x) for x in inst.getReal(reals)] + inst.getInteger(ints)


def parse_checks(text):
    out = []
    for item in filter(None, text.split(";")):
        name, rest = item.split("=")
        exp, tol = rest.split(":")
        out.append((name, float(exp), float(tol)))
    return out


# ------------------------------------------------------------------ the .fmu itself


def test_validate_fmu_has_no_problems(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_fmu_layout_and_model_description(fmu_path, md):
    names = zipfile.ZipFile(fmu_path).namelist()
    assert {"modelDescription.xml", "binaries/linux64/MaizeLab.so", "documentation/index.html"} <= set(names)
    assert md.fmiVersion == "2.0"
    assert md.modelExchange is None
    cs = md.coSimulation
    assert cs.modelIdentifier == "MaizeLab"
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canNotUseMemoryManagementFunctions
    assert not cs.canInterpolateInputs and not cs.canRunAsynchronuously
    assert md.guid.startswith("{") and len(md.guid) == 38
    units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        if v.type == "Real" and v.unit is not None:
            assert v.unit in units
    by = {v.name: v for v in md.modelVariables}
    assert by["tool_displacement"].unit == "m" and by["tool_force"].unit == "N" and by["tool_work"].unit == "J"
    assert by["kinetic_energy"].unit == "J" and by["dt"].unit == "s"
    assert by["scenario"].type == "String" and by["scenario"].start == "cantilever"
    for k in range(1, 9):
        assert by[f"input_{k}"].causality == "input"
        assert by[f"probe_{k}"].causality == "output"
        assert by[f"broken_bonds_class_{k}"].causality == "output"
    cats = {c for c in md.logCategories}
    assert {"logStatusError", "logStatusWarning", "logStatusDiscard", "logCalls", "logAll"} <= {
        getattr(c, "name", c) for c in cats
    }
    html = zipfile.ZipFile(fmu_path).read("documentation/index.html").decode()
    assert "ceil(h/dt_used" in html and "probe_names" in html


def test_every_fmi2_function_is_exported(unzipdir):
    lib = CDLL(str(unzipdir / "binaries" / "linux64" / "MaizeLab.so"))
    assert len(FMI2_FUNCTIONS) == 44
    for f in FMI2_FUNCTIONS:
        assert hasattr(lib, f), f


# ------------------------------------------------------------------ verification through simulate_fmu


def scenario_info(make, vr, name):
    inst = make()
    inst.setupExperiment(startTime=0.0)
    inst.setString([vr["scenario"]], [name])
    inst.enterInitializationMode()
    duration = inst.getReal([vr["duration"]])[0]
    checks = inst.getString([vr["checks"]])[0].decode()
    probes = inst.getString([vr["probe_names"]])[0].decode()
    inst.free()
    return duration, parse_checks(checks), probes


@pytest.mark.parametrize("name", VERIFICATION)
def test_verification_scenario_matches_analytic_answer(name, fmu_path, make, vr, md):
    duration, checks, _ = scenario_info(make, vr, name)
    assert checks, f"{name} has no analytic checks"
    variables = sorted({c[0] for c in checks})
    assert not any(v.startswith("lab:") for v in variables), variables
    res = simulate_fmu(
        str(fmu_path),
        start_values={"scenario": name},
        stop_time=duration,
        output_interval=duration / 50,
        output=variables,
    )
    assert math.isclose(res["time"][-1], duration, rel_tol=1e-9)
    for var, expected, tol in checks:
        got = float(res[var][-1])
        assert abs(got - expected) <= tol, f"{name}: {var} = {got}, expected {expected} ± {tol}"


def test_sub_step_rule_lands_on_every_communication_point(make, vr):
    inst = make()
    init(inst, vr)
    dt = inst.getReal([vr["dt_used"]])[0]
    t = 0.0
    for h in [2.5 * dt, dt / 10, dt, 7.000001 * dt, 1e-4]:
        inst.doStep(t, h)
        t += h
        assert math.isclose(inst.getReal([vr["engine_time"]])[0], t, rel_tol=1e-9)


def test_inputs_take_scenario_start_and_follow_the_master(make, vr):
    inst = make()
    init(inst, vr, "cantilever")
    assert inst.getString([vr["input_names"]])[0] == b"tip_force_y"
    assert inst.getReal([vr["input_1"]])[0] == -1.0e-3  # the scenario's start value
    inst.doStep(0.0, 0.01)
    d1 = inst.getReal([vr["probe_1"]])[0]
    inst.setReal([vr["input_1"]], [-2.0e-3])
    inst.doStep(0.01, 0.04)
    d2 = inst.getReal([vr["probe_1"]])[0]
    assert 1.8 < d2 / d1 < 2.2  # linear beam: twice the force, twice the deflection


def test_overrides_and_seed_parameters(make, vr):
    a = make()
    init(a, vr, "cantilever")
    a.doStep(0.0, 0.05)
    b = make()
    init(b, vr, "cantilever", overrides="bond_class.beam.youngs_modulus=2e9", seed=7)
    b.doStep(0.0, 0.05)
    ratio = b.getReal([vr["probe_1"]])[0] / a.getReal([vr["probe_1"]])[0]
    assert 0.45 < ratio < 0.6  # stiffer bonds: about half the deflection
    assert b.getInteger([vr["seed"]]) == [7]


@pytest.mark.parametrize("scenario,count,names,slot", [
    ("ED?set=calibrated-coarse", "probe_count", "probe_names", "probe_{}"),  # 16 probes: every slot
    ("CB?set=calibrated-coarse", "class_count", "class_names", "broken_bonds_class_{}"),  # 25 classes
])
def test_every_probe_and_class_of_the_experiments_has_a_slot(scenario, count, names, slot, make, vr):
    inst = make()
    inst.setupExperiment(startTime=0.0)
    inst.setString([vr["scenario"]], [scenario])
    inst.enterInitializationMode()
    n = inst.getInteger([vr[count]])[0]
    listed = [x for x in inst.getString([vr[names]])[0].decode().split(";") if x]
    inst.free()
    assert n > 8, f"{scenario}: {n} — the case the slots were grown for"
    assert len(listed) == n, f"{scenario}: {len(listed)} of {n} {names} exposed"
    assert slot.format(n) in vr, f"no variable {slot.format(n)}"


# ------------------------------------------------------------------ FMU state


@pytest.mark.parametrize("name", ["cantilever", "hertz_impact", "tensile_break"])
def test_fmu_state_get_set_and_serialize_continue_bit_identically(name, make, vr, md):
    inst = make()
    init(inst, vr, name)
    dur = inst.getReal([vr["duration"]])[0]
    h = dur / 40
    t = 0.0
    for _ in range(10):
        inst.doStep(t, h)
        t += h
    state = inst.getFMUstate()
    t_state = t
    ref = []
    for _ in range(20):
        inst.doStep(t, h)
        t += h
        ref.append(snapshot(inst, md))
    # in-memory roll back
    inst.setFMUstate(state)
    t = t_state
    for k in range(20):
        inst.doStep(t, h)
        t += h
        assert snapshot(inst, md) == ref[k]
    # serialize, continue in a fresh instance (different parameters before the restore)
    blob = inst.serializeFMUstate(state)
    assert blob[:8] == b"MZFMUST1"
    inst.freeFMUstate(state)
    other = make()
    other.setString([vr["scenario"]], ["axial_bar"])
    restored = other.deSerializeFMUstate(blob)
    other.setFMUstate(restored)
    other.freeFMUstate(restored)
    assert other.getString([vr["scenario_name"]])[0].decode() == name
    t = t_state
    for k in range(20):
        other.doStep(t, h)
        t += h
        assert snapshot(other, md) == ref[k]


def test_state_taken_in_instantiated_mode_restores_parameters(make, vr):
    inst = make()
    inst.setString([vr["scenario"]], ["axial_bar"])
    s = inst.getFMUstate()
    inst.setString([vr["scenario"]], ["cantilever"])
    inst.setFMUstate(s)
    inst.freeFMUstate(s)
    inst.setupExperiment(startTime=0.0)
    inst.enterInitializationMode()
    inst.exitInitializationMode()
    assert inst.getString([vr["scenario_name"]]) == [b"axial_bar"]


# ------------------------------------------------------------------ second importer


def test_second_importer_c_program_loads_and_steps_the_same_fmu(make, vr, md, unzipdir, tmpdir_session):
    src = pathlib.Path(__file__).parent / "importer.c"
    exe = tmpdir_session / "importer"
    cc = os.environ.get("CC", "cc")
    subprocess.run([cc, "-O1", "-o", str(exe), str(src), "-ldl"], check=True)
    n, h = 20, 0.0025
    so = unzipdir / "binaries" / "linux64" / "MaizeLab.so"
    r = subprocess.run([str(exe), str(so), md.guid, "cantilever", str(n), repr(h)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    assert "symbols 44" in lines and "wrong_guid refused" in lines and "state_roundtrip ok" in lines
    assert "wrong GUID" in r.stderr
    c_probe = [float(l.split()[2]) for l in lines if l.startswith("probe_1 ")]
    # the same communication points through fmpy: bit-identical results
    inst = make()
    init(inst, vr, "cantilever")
    t = 0.0
    for k in range(n):
        nxt = (k + 1) * h
        inst.doStep(t, nxt - t)
        t = nxt
        assert inst.getReal([vr["probe_1"]])[0] == c_probe[k]


# ------------------------------------------------------------------ bad input (item 6)


def test_nan_and_inf_inputs_are_errors_and_the_instance_can_roll_back(make, vr):
    for bad in [float("nan"), float("inf"), -float("inf")]:
        inst = make()
        init(inst, vr)
        inst.doStep(0.0, 1e-3)
        good = inst.getFMUstate()
        assert status_of(inst.setReal, [vr["input_1"]], [bad]) == ERROR
        assert inst.logged("input_1", "not finite", status=ERROR)
        # state error: stepping is refused until a roll back
        assert status_of(inst.doStep, 1e-3, 1e-3) == ERROR
        assert inst.logged("not allowed in state error")
        inst.setFMUstate(good)
        inst.doStep(1e-3, 1e-3)
        assert math.isfinite(inst.getReal([vr["probe_1"]])[0])
        inst.freeFMUstate(good)


def test_nan_and_bad_parameters_are_errors(make, vr):
    inst = make()
    assert status_of(inst.setReal, [vr["dt"]], [float("nan")]) == ERROR
    assert inst.logged("dt", "not finite", status=ERROR)
    inst.reset()  # back to instantiated, usable
    assert status_of(inst.setReal, [vr["dt"]], [-1.0]) == ERROR
    assert inst.logged("dt = -1", "must be >= 0")
    inst.reset()
    assert status_of(inst.setInteger, [vr["max_substeps"]], [0]) == ERROR
    assert inst.logged("max_substeps = 0")
    inst.reset()
    assert status_of(inst.setString, [vr["overrides"]], ["youngs_modulus"]) == ERROR
    assert inst.logged("overrides", "not name=value")
    inst.reset()
    inst.setString([vr["overrides"]], ["bond_class.beam.youngs_modulus=nan"])
    inst.setupExperiment(startTime=0.0)
    assert status_of(inst.enterInitializationMode) == ERROR
    assert inst.logged("bond_class.beam.youngs_modulus", "NaN")
    inst.reset()
    inst.setString([vr["overrides"]], ["no.such.parameter=1"])
    assert status_of(inst.enterInitializationMode) == ERROR
    assert inst.logged("no parameter 'no.such.parameter'")
    inst.reset()
    assert status_of(inst.setupExperiment, None, float("nan")) == ERROR
    assert inst.logged("startTime = NaN")
    # after all that, a reset instance still runs
    inst.reset()
    init(inst, vr)
    inst.doStep(0.0, 1e-3)


@pytest.mark.parametrize("h", [0.0, -1e-3, float("nan"), float("inf")])
def test_zero_negative_nonfinite_communication_step_is_an_error(h, make, vr):
    inst = make()
    init(inst, vr)
    assert status_of(inst.doStep, 0.0, h) == ERROR
    assert inst.logged("communicationStepSize", "must be finite and > 0", status=ERROR)
    inst.reset()
    init(inst, vr)
    inst.doStep(0.0, 1e-3)


def test_huge_communication_step_is_discarded_and_rolled_back(make, vr):
    inst = make()
    init(inst, vr)
    inst.doStep(0.0, 1e-3)
    good = inst.getFMUstate()
    assert status_of(inst.doStep, 1e-3, 1e3) == DISCARD
    assert inst.logged("max_substeps", "nothing computed", status=DISCARD)
    assert inst.getStatus(fmi2DoStepStatus) == DISCARD
    assert inst.getRealStatus(fmi2LastSuccessfulTime) == 1e-3
    assert status_of(inst.doStep, 1e-3, 1e-3) == ERROR  # stepFailed: no further steps
    inst.setFMUstate(good)
    inst.doStep(1e-3, 1e-3)
    # with a larger bound the same step is allowed (just many sub-steps)
    other = make()
    init(other, vr, max_substeps=2_000_000_000)
    dt = other.getReal([vr["dt_used"]])[0]
    other.doStep(0.0, 20 * dt)


def test_wrong_guid_gives_null_and_a_message(make):
    inst = make(guid="{00000000-0000-0000-0000-000000000000}", instantiate=False)
    with pytest.raises(Exception, match="Failed to instantiate"):
        inst.slave.instantiate(callbacks=inst.callbacks)
    assert inst.logged("wrong GUID", "{00000000-0000-0000-0000-000000000000}", status=ERROR)
    inst.freed = True


def test_model_exchange_instantiation_gives_null(make, md, unzipdir):
    inst = make(instantiate=False)
    f = inst.slave.dll.fmi2Instantiate
    f.restype = c_void_p
    from ctypes import byref

    c = f(b"me", 0, md.guid.encode(), b"", byref(inst.callbacks), 0, 0)
    assert c is None
    assert inst.logged("Co-Simulation", "fmi2ModelExchange")
    inst.freed = True
    inst.slave.freeLibrary()


def test_calls_out_of_order_are_errors(make, vr):
    cases = [
        (lambda i: i.doStep(0.0, 1e-3), "fmi2DoStep", "instantiated"),
        (lambda i: i.exitInitializationMode(), "fmi2ExitInitializationMode", "instantiated"),
        (lambda i: i.getReal([vr["probe_1"]]), "fmi2GetReal", "instantiated"),
        (lambda i: i.terminate(), "fmi2Terminate", "instantiated"),
    ]
    for call, fname, state in cases:
        inst = make()
        assert status_of(call, inst) == ERROR
        assert inst.logged(fname, "illegal call sequence", state, status=ERROR)
        inst.reset()
        init(inst, vr)  # usable again after fmi2Reset
    inst = make()
    init(inst, vr)
    assert status_of(inst.setupExperiment, None, 0.0) == ERROR
    assert inst.logged("fmi2SetupExperiment", "stepComplete")
    inst = make()
    init(inst, vr)
    assert status_of(inst.setString, [vr["scenario"]], ["axial_bar"]) == ERROR
    assert inst.logged("'scenario'", "cannot be set in state stepComplete")
    inst = make()
    init(inst, vr)
    inst.doStep(0.0, 1e-3)
    assert status_of(inst.doStep, 5e-3, 1e-3) == ERROR
    assert inst.logged("currentCommunicationPoint = 0.005", "the FMU is at t = 0.001")
    inst = make()
    init(inst, vr)
    inst.terminate()
    assert status_of(inst.doStep, 0.0, 1e-3) == ERROR
    assert inst.logged("fmi2DoStep", "terminated")
    inst = make()
    inst.setupExperiment(startTime=0.0, stopTime=1e-3)
    inst.enterInitializationMode()
    inst.exitInitializationMode()
    assert status_of(inst.doStep, 0.0, 2e-3) == ERROR
    assert inst.logged("after stopTime")


def test_unknown_and_mistyped_value_references_are_errors(make, vr):
    for call, words in [
        (lambda i: i.getReal([9999]), ["unknown value reference 9999"]),
        (lambda i: i.setReal([9999], [1.0]), ["unknown value reference 9999"]),
        (lambda i: i.getInteger([12345]), ["unknown value reference 12345"]),
        (lambda i: i.getString([7777]), ["unknown value reference 7777"]),
        (lambda i: i.getBoolean([0]), ["value reference 0", "of type String, not Boolean"]),
        (lambda i: i.getReal([vr["seed"]]), ["'seed'", "of type Integer, not Real"]),
        (lambda i: i.setReal([vr["probe_1"]], [1.0]), ["'probe_1'", "cannot be set"]),
    ]:
        inst = make()
        init(inst, vr)
        assert status_of(call, inst) == ERROR
        assert inst.logged(*words, status=ERROR)


@pytest.mark.parametrize(
    "scenario,words",
    [
        ("missing.toml", ["missing.toml", "No such file"]),
        ("malformed.toml", ["malformed.toml", "parse error"]),
        ("no_such_builtin", ["no_such_builtin", "neither a built-in"]),
    ],
)
def test_missing_or_malformed_scenario_is_an_error(scenario, words, make, vr):
    inst = make()
    path = scenario if scenario == "no_such_builtin" else str(SCENARIOS / scenario)
    inst.setString([vr["scenario"]], [path])
    inst.setupExperiment(startTime=0.0)
    assert status_of(inst.enterInitializationMode) == ERROR
    assert inst.logged(*words, status=ERROR)
    inst.reset()
    init(inst, vr)


def test_capacity_exceeded_at_build_is_an_error(make, vr):
    inst = make()
    inst.setString([vr["scenario"]], [str(SCENARIOS / "bond_capacity.toml")])
    inst.setupExperiment(startTime=0.0)
    assert status_of(inst.enterInitializationMode) == ERROR
    assert inst.logged("capacity exceeded", "Bonds", status=ERROR)


def test_memory_over_the_budget_is_an_error_not_an_abort(make, vr):
    # 1e11 spheres: refused against the default budget, before anything is allocated
    inst = make()
    inst.setString([vr["scenario"]], [str(SCENARIOS / "huge_chain.toml")])
    inst.setupExperiment(startTime=0.0)
    assert status_of(inst.enterInitializationMode) == ERROR
    assert inst.logged("memory budget exceeded", "GB", status=ERROR)
    # a real stalk sample over a 1 MB budget; within the default it builds
    small = make()
    small.setString([vr["scenario"]], ["SC?internode=4"])
    assert status_of(small.setInteger, [vr["memory_budget_mb"]], [-1]) == ERROR
    small.reset()
    small.setString([vr["scenario"]], ["SC?internode=4"])
    small.setInteger([vr["memory_budget_mb"]], [1])
    small.setupExperiment(startTime=0.0)
    assert status_of(small.enterInitializationMode) == ERROR
    assert small.logged("memory budget exceeded", "budget is 1000000 bytes", status=ERROR)
    small.reset()
    small.setInteger([vr["memory_budget_mb"]], [0])
    init(small, vr, "SC?internode=4")


@pytest.mark.parametrize("override, field", [
    ("material.grain.youngs_modulus=-1e8", "material.youngs_modulus"),
    ("material.grain.poisson_ratio=0.5", "material.poisson_ratio"),
    ("material.grain.density=0", "material.density"),
    ("bond_class.beam.youngs_modulus=nan", "bond_class.beam.youngs_modulus"),
    ("bond_class.beam.poisson_ratio=-1", "bond.poisson_ratio"),
    ("bond_class.beam.radius_multiplier=0", "bond.radius_multiplier"),
    ("bond_class.beam.tensile_strength=-5e6", "bond.tensile_strength"),
    ("bond_class.beam.damping=1", "bond.damping"),
    ("numerics.density_scale=0.5", "density_scale"),
])
def test_a_bad_physical_value_is_an_error_naming_the_field_and_its_range(override, field, make, vr):
    inst = make()
    inst.setString([vr["scenario"]], ["cantilever"])
    inst.setString([vr["overrides"]], [override])
    inst.setupExperiment(startTime=0.0)
    assert status_of(inst.enterInitializationMode) == ERROR
    assert inst.logged(field, "must be", status=ERROR), inst.messages


def test_capacity_exceeded_during_a_step_is_discarded(make, vr):
    inst = make()
    init(inst, vr, str(SCENARIOS / "geometry_capacity.toml"))
    assert status_of(inst.doStep, 0.0, 1e-4) == DISCARD
    assert inst.logged("capacity exceeded", "GeometryContacts", "last good sub-step", status=DISCARD)
    last = inst.getRealStatus(fmi2LastSuccessfulTime)
    assert 0.0 <= last < 1e-4
    assert inst.getReal([vr["engine_time"]])[0] == pytest.approx(last, abs=1e-12)
    inst.terminate()  # stepFailed → terminated, as the standard allows
    assert math.isfinite(inst.getReal([vr["kinetic_energy"]])[0])


def test_time_step_above_the_stability_limit_is_an_error(make, vr):
    for dt in [1e-3, 1e300]:
        inst = make()
        inst.setupExperiment(startTime=0.0)
        inst.setReal([vr["dt"]], [dt])
        assert status_of(inst.enterInitializationMode) == ERROR
        assert inst.logged("above the stability limit", status=ERROR)


def fnv1a(b):
    h = 0xCBF29CE484222325
    for x in b:
        h ^= x
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def test_corrupted_serialized_state_is_an_error(make, vr, md):
    inst = make()
    init(inst, vr, "hertz_impact")
    inst.doStep(0.0, 1e-4)
    s = inst.getFMUstate()
    blob = bytearray(inst.serializeFMUstate(s))
    cases = []
    flipped = bytearray(blob)
    flipped[len(blob) // 2] ^= 0x55
    cases.append((bytes(flipped), ["checksum mismatch"]))
    cases.append((bytes(blob[:-20]), ["corrupted"]))
    cases.append((b"garbage" * 10, ["bad magic"]))
    cases.append((b"", ["bad magic"]))
    foreign = bytearray(blob)
    foreign[10] ^= 0x01  # a GUID byte, with a fixed-up checksum
    foreign[-8:] = struct.pack("<Q", fnv1a(foreign[:-8]))
    cases.append((bytes(foreign), ["another FMU"]))
    for data, words in cases:
        inst.messages.clear()
        assert status_of(inst.deSerializeFMUstate, data) == ERROR, words
        assert inst.logged(*words, status=ERROR), (words, inst.messages)
        inst.setFMUstate(s)  # roll back out of state error
    # a state whose outer checksum is right but whose engine snapshot is damaged: accepted by
    # fmi2DeSerializeFMUstate, refused by fmi2SetFMUstate (the engine checks its own checksum)
    inner = bytearray(blob)
    inner[-40] ^= 0xFF
    inner[-8:] = struct.pack("<Q", fnv1a(inner[:-8]))
    st = inst.deSerializeFMUstate(bytes(inner))
    inst.messages.clear()
    before = inst.getReal([vr["probe_1"]])
    assert status_of(inst.setFMUstate, st) == ERROR
    assert inst.logged("cannot restore", status=ERROR)
    inst.setFMUstate(s)
    assert inst.getReal([vr["probe_1"]]) == before
    inst.doStep(1e-4, 1e-4)
    inst.freeFMUstate(st)
    inst.freeFMUstate(s)


def test_a_huge_length_field_in_a_state_is_an_error_not_a_fatal(make, vr):
    """Every 8-byte window of a serialized state set to a length near 2^64 (checksum fixed
    up, so only the field is wrong): fmi2DeSerializeFMUstate or fmi2SetFMUstate refuse it
    with fmi2Error at worst, never fmi2Fatal, and the instance still steps afterwards. A
    length read from the bytes must not wrap round the bounds check."""
    inst = make()
    init(inst, vr, "hertz_impact")
    inst.doStep(0.0, 1e-4)
    s = inst.getFMUstate()
    blob = bytearray(inst.serializeFMUstate(s))
    refused = 0
    for at in range(8, len(blob) - 16):
        for huge in (0xFFFFFFFFFFFFFFFF, 0xFFFFFFFFFFFFFFF0):
            bad = bytearray(blob)
            bad[at:at + 8] = struct.pack("<Q", huge)
            bad[-8:] = struct.pack("<Q", fnv1a(bad[:-8]))
            try:
                st, code = inst.deSerializeFMUstate(bytes(bad)), OK
            except FMICallException as e:
                st, code = None, e.status
            assert code in (OK, ERROR), (at, code)
            if st is not None:
                code = status_of(inst.setFMUstate, st)
                inst.freeFMUstate(st)
                assert code in (OK, ERROR), (at, code)
            refused += code == ERROR
            assert status_of(inst.setFMUstate, s) == OK, at  # the instance is still usable
    assert refused > 0
    inst.doStep(1e-4, 1e-4)
    inst.freeFMUstate(s)


def test_unsupported_functions_log_and_return_error(make, vr):
    inst = make()
    init(inst, vr)
    lib = inst.slave.dll
    f = lib.fmi2SetTime
    f.argtypes, f.restype = [c_void_p, c_double], c_int
    assert f(inst.slave.component, 0.0) == ERROR
    assert inst.logged("fmi2SetTime", "Model Exchange", status=ERROR)
    inst.reset()
    init(inst, vr)
    g = lib.fmi2CancelStep
    g.argtypes, g.restype = [c_void_p], c_int
    assert g(inst.slave.component) == ERROR
    assert inst.logged("fmi2CancelStep", "nothing to cancel")
    inst.reset()
    init(inst, vr)
    assert status_of(inst.setRealInputDerivatives, [vr["input_1"]], [1], [0.0]) == ERROR
    assert inst.logged("canInterpolateInputs = false")
    inst.reset()
    assert status_of(inst.setDebugLogging, True, ["noSuchCategory"]) == ERROR
    assert inst.logged("unknown log category 'noSuchCategory'")


def test_debug_logging_categories(make, vr):
    inst = make(logging_on=False)
    init(inst, vr)
    inst.doStep(0.0, 1e-3)
    assert not any(c == "logCalls" for _, c, _ in inst.messages)
    inst.setDebugLogging(True, ["logCalls"])
    inst.doStep(1e-3, 1e-3)
    assert inst.logged("fmi2DoStep(currentCommunicationPoint = 0.001")
    inst.setDebugLogging(False, [])
    inst.messages.clear()
    inst.doStep(2e-3, 1e-3)
    assert inst.messages == []
