"""The MaizeHeaderRow FMU through fmpy (issue 32, item 3): validation, simulate_fmu, FMU state,
bad input. All with ``stalk=rigid`` (the stalk fixed, only shank and ear move: the cheap variant;
the flexible plant costs ~0.2 s per engine step, docs/row_unit.md) and, except where settling is
the point, ``settle = false``. The settled plant as a state a new instance continues from is
checked in fmu/header_row/tests/model.rs (settling the rigid plant takes ~0.47 s of engine time,
~25 s of wall time here).
"""

import math
import pathlib
import sys

import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import fmi2DoStepStatus, fmi2LastSuccessfulTime
from fmpy.validation import validate_fmu

from conftest import extracted, instance_factory, value_references
from fmi_status import DISCARD, ERROR, OK, status_of

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "python"))
from maizedem import cosim  # noqa: E402

RIGID = {"options": "stalk=rigid", "settle": False}
WORKS = ["work_roller_left", "work_roller_right", "work_chopper", "work_deck", "work_chains", "work_support"]
STORED = ["kinetic_energy", "bond_energy", "contact_energy"]


@pytest.fixture(scope="module")
def row_fmu(fmu_paths):
    return fmu_paths["MaizeHeaderRow"]


@pytest.fixture(scope="module")
def rmd(row_fmu):
    return read_model_description(str(row_fmu))


@pytest.fixture(scope="module")
def rvr(rmd):
    return value_references(rmd)


@pytest.fixture(scope="module")
def runzip(row_fmu):
    yield from extracted(row_fmu)


@pytest.fixture
def rmake(rmd, runzip):
    yield from instance_factory(rmd, runzip)


def started(inst, vr, settle=False, reals=None):
    inst.setupExperiment(startTime=0.0)
    inst.setString([vr["options"]], ["stalk=rigid"])
    inst.setBoolean([vr["settle"]], [settle])
    for k, v in (reals or {}).items():
        inst.setReal([vr[k]], [v])
    inst.enterInitializationMode()
    inst.exitInitializationMode()
    return inst


def outputs(inst, md):
    reals = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    ints = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Integer"]
    bools = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Boolean"]
    return inst.getReal(reals) + inst.getInteger(ints) + inst.getBoolean(bools)


def test_validates_and_declares_the_machine_interface(row_fmu, rmd):
    assert validate_fmu(str(row_fmu)) == []
    v = {x.name: x for x in rmd.modelVariables}
    assert rmd.coSimulation.modelIdentifier == "MaizeHeaderRow"
    assert rmd.coSimulation.canGetAndSetFMUstate and rmd.coSimulation.canSerializeFMUstate
    for name, start in [("forward_speed", 2.0), ("stalk_roller_speed", 400.0), ("chopper_speed", 3500.0), ("chain_speed", 4.0)]:
        assert v[name].causality == "input" and v[name].variability == "continuous", name
        assert float(v[name].start) == start, name
    for name in ["roller_left_torque", "roller_right_torque", "chopper_torque", "ear_force", "ear_speed", "detachment_time",
                 "engine_time", "cut_pieces", "broken_bonds", "broken_bonds_class_1", "broken_bonds_class_32"] + WORKS + STORED:
        assert v[name].causality == "output", name
    assert v["detached"].type == "Boolean" and v["cut_pieces"].type == "Integer"
    assert v["settle"].type == "Boolean" and v["settle"].start == "true"
    for name in ["options", "resolution", "seed", "max_substeps", "threads", "memory_budget_mb", "settle_max_time"]:
        assert v[name].causality == "parameter", name


def test_simulate_fmu_runs_the_rigid_plant_with_its_energy_balance(row_fmu):
    r = simulate_fmu(str(row_fmu), stop_time=0.01, output_interval=1e-3, start_values=RIGID,
                     output=["engine_time", "ear_speed", "potential_energy", "dissipated_energy", "released_energy",
                             "detached", "broken_bonds"] + WORKS + STORED)
    assert len(r) == 11
    assert r["engine_time"] == pytest.approx(r["time"], abs=1e-12)
    s, e = r[0], r[-1]
    # unsettled, the shank and ear sag under gravity: potential energy goes into motion, damping, bonds
    assert e["potential_energy"] < s["potential_energy"]
    assert e["ear_speed"] > 1e-3
    assert not e["detached"] and e["broken_bonds"] == 0
    # bookkeeping (docs/row_unit.md): sum of works - d potential = d stored + dissipated + released;
    # measured 0.06 % over 0.02 s at the default dt (0.5 of the stability limit)
    work = sum(e[n] - s[n] for n in WORKS) - (e["potential_energy"] - s["potential_energy"])
    spent = sum(e[n] - s[n] for n in STORED) + (e["dissipated_energy"] - s["dissipated_energy"]) + (e["released_energy"] - s["released_energy"])
    assert work > 1e-4
    assert spent == pytest.approx(work, rel=0.01)


def test_state_get_set_and_serialize_continue_bit_identically(rmake, rvr, rmd):
    inst = started(rmake(), rvr)
    h, t = 1e-4, 0.0
    for _ in range(3):
        inst.doStep(t, h)
        t += h
    state, t_state = inst.getFMUstate(), t
    speeds = [(2.0 + 0.5 * k, 400.0 if k % 2 else -350.0, 3500.0 - 100 * k, 4.0 + k) for k in range(6)]
    names = ["forward_speed", "stalk_roller_speed", "chopper_speed", "chain_speed"]

    def run(i):
        out, tt = [], t_state
        for sp in speeds:
            i.setReal([rvr[n] for n in names], list(sp))
            i.doStep(tt, h)
            tt += h
            out.append(outputs(i, rmd))
        return out

    ref = run(inst)
    inst.setFMUstate(state)
    assert run(inst) == ref
    blob = inst.serializeFMUstate(state)
    assert blob[:8] == b"MZFMUST1"
    inst.freeFMUstate(state)
    other = rmake()  # never initialised, default (flexible, settling) parameters: the state brings its own
    restored = other.deSerializeFMUstate(blob)
    other.setFMUstate(restored)
    other.freeFMUstate(restored)
    assert other.getString([rvr["options"]]) == [b"stalk=rigid"]
    assert run(other) == ref
    corrupted = bytearray(blob)
    corrupted[len(corrupted) // 2] ^= 0xFF
    assert status_of(other.deSerializeFMUstate, bytes(corrupted)) == ERROR
    assert other.logged("checksum mismatch")


@pytest.mark.parametrize("name", ["forward_speed", "stalk_roller_speed", "chopper_speed", "chain_speed"])
def test_non_finite_and_absurd_speeds_are_errors_and_the_instance_rolls_back(rmake, rvr, rmd, name):
    inst = started(rmake(), rvr)
    inst.doStep(0.0, 1e-4)
    limit = {"forward_speed": 10.0, "stalk_roller_speed": 2000.0, "chopper_speed": 10000.0, "chain_speed": 20.0}[name]
    # reversing within the limit is allowed
    assert status_of(inst.setReal, [rvr[name]], [-0.9 * limit]) == OK
    state = inst.getFMUstate()
    before = outputs(inst, rmd)
    for value, words in [(float("nan"), ["rejected: the value is not finite"]), (float("inf"), ["rejected: the value is not finite"]),
                         (-float("inf"), ["rejected: the value is not finite"]),
                         (1.5 * limit, ["beyond the stated limit", f"<= {limit:g}", "not applied"]),
                         (-1.5 * limit, ["beyond the stated limit", f"<= {limit:g}", "not applied"])]:
        assert status_of(inst.setReal, [rvr[name]], [value]) == ERROR, value
        assert inst.logged(name, *words, status=ERROR), value
        assert inst.getReal([rvr[name]])[0] == -0.9 * limit, "the refused value was not applied"
        # state error: no step; a roll-back brings the instance back, and it continues
        assert status_of(inst.doStep, 1e-4, 1e-4) == ERROR
        inst.setFMUstate(state)
        assert outputs(inst, rmd) == before
    assert status_of(inst.doStep, 1e-4, 1e-4) == OK
    assert math.isfinite(inst.getReal([rvr["ear_speed"]])[0])


def test_huge_step_is_discarded_naming_max_substeps(rmake, rvr, rmd):
    inst = started(rmake(), rvr)
    inst.doStep(0.0, 1e-4)
    state = inst.getFMUstate()
    before = outputs(inst, rmd)
    assert status_of(inst.doStep, 1e-4, 1e3) == DISCARD
    assert inst.logged("max_substeps = 10000000", "step refused, nothing computed", status=DISCARD)
    assert inst.getStatus(fmi2DoStepStatus) == DISCARD
    assert inst.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(1e-4)
    assert outputs(inst, rmd) == before
    inst.setFMUstate(state)
    assert status_of(inst.doStep, 1e-4, 1e-4) == OK


def test_a_plant_that_does_not_settle_in_time_is_an_error_with_the_reason(rmake, rvr):
    inst = rmake()
    inst.setupExperiment(startTime=0.0)
    inst.setString([rvr["options"]], ["stalk=rigid"])
    inst.setReal([rvr["settle_max_time"]], [5e-3])
    inst.enterInitializationMode()
    assert status_of(inst.exitInitializationMode) == ERROR
    assert inst.logged("did not settle within 0.005 s", "set settle = false", status=ERROR)
    assert math.isfinite(inst.getReal([rvr["ear_speed"]])[0])
    assert status_of(inst.doStep, 0.0, 1e-4) == ERROR


def test_bad_parameters_are_errors_with_the_reason(rmake, rvr):
    for name, value, words in [("options", "seed=2", "seed is a parameter of its own"),
                               ("options", "stalk", "is not name=value"),
                               ("resolution", "fine", "must be coarse, thesis or empty")]:
        inst = rmake()
        assert status_of(inst.setString, [rvr[name]], [value]) == ERROR, value
        assert inst.logged(words, status=ERROR), value
    inst = rmake()
    inst.setupExperiment(startTime=0.0)
    inst.setString([rvr["options"]], ["stalk=wobbly"])
    assert status_of(inst.enterInitializationMode) == ERROR
    assert inst.logged("row unit 'RU?stalk=wobbly'", status=ERROR)
    inst = rmake()
    assert status_of(inst.setInteger, [rvr["max_substeps"]], [0]) == ERROR
    assert inst.logged("max_substeps = 0 rejected", status=ERROR)


def test_coupled_with_maizedrive_through_an_ssp(fmu_paths, tmp_path):
    """MaizeDrive turning the row unit's stalk rollers (python/maizedem/cosim.py, Jacobi). With
    stalk=rigid the fixed stalk has no geometry contacts, so the roller torque is 0 and this
    checks the wiring, not a load: the plant runs at the drive's speed of t_k, the drive holds
    the plant's torque of t_k, both clocks agree."""
    from fmpy.ssp.ssd import read_ssd

    ssp = cosim.write_header_row_ssp(tmp_path / "HeaderRowDrive.ssp", fmu_paths["MaizeDrive"], fmu_paths["MaizeHeaderRow"])
    sys_ = read_ssd(str(ssp)).system  # SSP 1.0 schema
    assert [e.name for e in sys_.elements] == ["Drive", "Plant"]
    assert [(c.startConnector, c.endConnector) for c in sys_.connections] == [
        ("roller_speed_rpm", "stalk_roller_speed"), ("roller_left_torque", "load_torque")]
    rec = cosim.run(ssp, 5e-3, 5e-4, progress=False, record=cosim.HEADER_ROW_RECORD)
    assert list(rec["Plant.stalk_roller_speed"]) == list(rec["Drive.roller_speed_rpm"])
    assert list(rec["Drive.load_torque_applied"][1:]) == list(rec["Plant.roller_left_torque"][:-1])
    assert rec["Plant.engine_time"] == pytest.approx(rec["t"], abs=1e-12)
    s = cosim.header_row_summary(rec)
    assert s["peak_roller_left_torque_Nm"] == 0.0 and s["drive_load_work_J"] == 0.0
    assert s["roller_speed_end_rpm"] == pytest.approx(400.0, abs=1e-6)
