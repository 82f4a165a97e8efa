"""The MaizeDrive FMU through fmpy (issue 32, item 4): validation, simulate_fmu, FMU state,
bad input. The closed-form checks of the drive itself are in fmu/drive/tests/analytic.rs
(cargo test -p maizedem-fmu-drive); here the same figures are checked through the FMU binary.
"""

import math

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import fmi2DoStepStatus, fmi2LastSuccessfulTime
from fmpy.validation import validate_fmu

from conftest import extracted, instance_factory, value_references
from fmi_status import DISCARD, ERROR, OK, status_of

RPM = 30.0 / math.pi


@pytest.fixture(scope="module")
def drive_fmu(fmu_paths):
    return fmu_paths["MaizeDrive"]


@pytest.fixture(scope="module")
def dmd(drive_fmu):
    return read_model_description(str(drive_fmu))


@pytest.fixture(scope="module")
def dvr(dmd):
    return value_references(dmd)


@pytest.fixture(scope="module")
def dunzip(drive_fmu):
    yield from extracted(drive_fmu)


@pytest.fixture
def dmake(dmd, dunzip):
    yield from instance_factory(dmd, dunzip)


def started(inst, vr, reals=None):
    inst.setupExperiment(startTime=0.0)
    for k, v in (reals or {}).items():
        inst.setReal([vr[k]], [v])
    inst.enterInitializationMode()
    inst.exitInitializationMode()
    return inst


def outputs(inst, md):
    return [inst.getReal([v.valueReference])[0] for v in md.modelVariables if v.causality == "output" and v.type == "Real"]


def test_validates_and_declares_the_data_file_defaults(drive_fmu, dmd):
    assert validate_fmu(str(drive_fmu)) == []
    v = {x.name: x for x in dmd.modelVariables}
    assert dmd.coSimulation.modelIdentifier == "MaizeDrive"
    assert float(v["speed_setpoint"].start) == pytest.approx(400.0 / RPM, rel=1e-15), "400 rpm, thesis 5.5"
    assert v["load_torque"].causality == "input" and v["load_torque"].unit == "N.m"
    assert "source: 5.5" in v["speed_setpoint"].description
    for name in ["gear_ratio", "kp", "roller_inertia"]:
        assert "data/drive.toml" in v[name].description, name
    for name in ["roller_speed", "roller_speed_rpm", "motor_torque", "load_work", "motor_mechanical_energy",
                 "motor_electrical_energy", "shaft_kinetic_energy"]:
        assert v[name].causality == "output", name


def test_simulate_fmu_spins_up_to_the_setpoint_with_the_energy_balance(drive_fmu):
    r = simulate_fmu(str(drive_fmu), stop_time=1.0, output_interval=1e-2,
                     start_values={"load_torque": 30.0},
                     output=["roller_speed_rpm", "drive_torque", "load_work", "motor_mechanical_energy",
                             "motor_electrical_energy", "friction_loss", "shaft_kinetic_energy", "energy_residual"])
    end = r[-1]
    assert end["roller_speed_rpm"] == pytest.approx(400.0, abs=1e-3)
    # steady state: the drive carries the load and the viscous loss (0.02 N.m.s/rad x 41.89 rad/s)
    assert end["drive_torque"] == pytest.approx(30.0 + 0.02 * 400 / RPM, abs=1e-3)
    balance = end["load_work"] + end["friction_loss"] + end["shaft_kinetic_energy"]
    assert end["motor_mechanical_energy"] == pytest.approx(balance, rel=1e-9)
    assert np.max(np.abs(r["energy_residual"])) < 1e-8 * end["motor_mechanical_energy"]
    assert end["motor_electrical_energy"] > end["motor_mechanical_energy"]
    # the load work is the integral of 30 N.m over the angle: speed ramps up, then 41.9 rad/s
    assert end["load_work"] == pytest.approx(30.0 * 41.888 * 1.0, rel=0.05)


def test_state_get_set_and_serialize_continue_bit_identically(dmake, dvr, dmd):
    inst = started(dmake(), dvr)
    h, t = 1e-3, 0.0
    for _ in range(30):
        inst.doStep(t, h)
        t += h
    state, t_state = inst.getFMUstate(), t
    ref = []
    for k in range(40):
        inst.setReal([dvr["load_torque"]], [20.0 * math.sin(0.3 * k)])
        inst.doStep(t, h)
        t += h
        ref.append(outputs(inst, dmd))
    inst.setFMUstate(state)
    t = t_state
    for k in range(40):
        inst.setReal([dvr["load_torque"]], [20.0 * math.sin(0.3 * k)])
        inst.doStep(t, h)
        t += h
        assert outputs(inst, dmd) == ref[k]
    blob = inst.serializeFMUstate(state)
    assert blob[:8] == b"MZFMUST1"
    inst.freeFMUstate(state)
    other = dmake()
    other.setReal([dvr["kp"]], [1.0])  # other parameters before the restore: the state brings its own
    restored = other.deSerializeFMUstate(blob)
    other.setFMUstate(restored)
    other.freeFMUstate(restored)
    assert other.getReal([dvr["kp"]])[0] == pytest.approx(5.4825)
    t = t_state
    for k in range(40):
        other.setReal([dvr["load_torque"]], [20.0 * math.sin(0.3 * k)])
        other.doStep(t, h)
        t += h
        assert outputs(other, dmd) == ref[k]
    # a corrupted state is refused
    corrupted = bytearray(blob)
    corrupted[len(corrupted) // 2] ^= 0xFF
    assert status_of(other.deSerializeFMUstate, bytes(corrupted)) == ERROR
    assert other.logged("checksum mismatch")


@pytest.mark.parametrize("name", ["load_torque", "speed_setpoint"])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_inputs_are_errors_naming_the_input(dmake, dvr, name, value):
    inst = started(dmake(), dvr)
    inst.doStep(0.0, 1e-3)
    assert status_of(inst.setReal, [dvr[name]], [value]) == ERROR
    assert inst.logged(name, "rejected: the value is not finite", status=ERROR)
    # the instance is in state error and stays consistent: diagnosis still answers
    assert status_of(inst.doStep, 1e-3, 1e-3) == ERROR
    assert math.isfinite(inst.getReal([dvr["roller_speed"]])[0])


def test_unreachable_setpoint_and_bad_parameters_are_errors_with_the_reason(dmake, dvr):
    inst = started(dmake(), dvr)
    # 10000 rpm x gear 7.5 is far above the motor's 4500 rpm
    assert status_of(inst.setReal, [dvr["speed_setpoint"]], [10000.0 / RPM]) == ERROR
    assert inst.logged("speed_setpoint", "above motor_max_speed", status=ERROR)
    # reversing is allowed
    inst2 = started(dmake(), dvr, {"speed_setpoint": -400.0 / RPM})
    for k in range(200):
        inst2.doStep(k * 1e-2, 1e-2)
    assert inst2.getReal([dvr["roller_speed_rpm"]])[0] == pytest.approx(-400.0, abs=1e-3)
    for name, value, words in [("gear_ratio", 0.0, "must be > 0"), ("roller_inertia", -1.0, "must be >= 0"),
                               ("max_step", -1e-4, "must be > 0"), ("kp", -1.0, "must be >= 0")]:
        i = dmake()
        assert status_of(i.setReal, [dvr[name]], [value]) == ERROR, name
        assert i.logged(name, words, status=ERROR), name
    i = dmake()
    i.setupExperiment(startTime=0.0)
    i.setReal([dvr["motor_max_speed"]], [100.0])  # below the base speed 314 rad/s
    assert status_of(i.enterInitializationMode) == ERROR
    assert i.logged("motor_max_speed", "below motor_base_speed", status=ERROR)
    i = dmake()
    i.setupExperiment(startTime=0.0)
    i.setReal([dvr["roller_inertia"]], [0.0])
    i.setReal([dvr["motor_inertia"]], [0.0])
    assert status_of(i.enterInitializationMode) == ERROR
    assert i.logged("total inertia", status=ERROR)


def test_huge_step_is_discarded_and_rolled_back(dmake, dvr):
    inst = started(dmake(), dvr)
    inst.doStep(0.0, 1e-3)
    state = inst.getFMUstate()
    before = inst.getReal([dvr["roller_speed"]])[0]
    assert status_of(inst.doStep, 1e-3, 1e4) == DISCARD  # 1e8 sub-steps of 1e-4 s > 1e7
    assert inst.logged("max_substeps", "step refused, nothing computed", status=DISCARD)
    assert inst.getStatus(fmi2DoStepStatus) == DISCARD
    assert inst.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(1e-3)
    assert inst.getReal([dvr["roller_speed"]])[0] == before
    inst.setFMUstate(state)
    assert status_of(inst.doStep, 1e-3, 1e-3) == OK


def test_state_machine_of_the_shared_layer(dmake, dvr):
    inst = dmake()
    assert status_of(inst.doStep, 0.0, 1e-3) == ERROR
    assert inst.logged("fmi2DoStep", "illegal call sequence", "instantiated", status=ERROR)
    inst = started(dmake(), dvr)
    assert status_of(inst.setReal, [dvr["kp"]], [1.0]) == ERROR
    assert inst.logged("'kp'", "cannot be set in state stepComplete", status=ERROR)
    inst = started(dmake(), dvr)
    assert status_of(inst.doStep, 0.5, 1e-3) == ERROR
    assert inst.logged("currentCommunicationPoint", status=ERROR)
    inst = started(dmake(), dvr)
    inst.terminate()
    assert status_of(inst.doStep, 0.0, 1e-3) == ERROR
    inst.reset()
    started(inst, dvr)
    assert status_of(inst.doStep, 0.0, 1e-3) == OK


def test_a_maizelab_state_is_refused_as_foreign(make, vr, dmake):
    lab = make()
    lab.setupExperiment(startTime=0.0)
    lab.enterInitializationMode()
    lab.exitInitializationMode()
    s = lab.getFMUstate()
    blob = lab.serializeFMUstate(s)
    lab.freeFMUstate(s)
    drive = dmake()
    assert status_of(drive.deSerializeFMUstate, blob) == ERROR
    assert drive.logged("belongs to another FMU", status=ERROR)
