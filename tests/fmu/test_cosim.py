"""MaizeDrive coupled to the plant (MaizeLab running tests/fmu/scenarios/roller_pinch.toml, the
stand-in until the MaizeHeaderRow FMU exists) through the SSP file and the Jacobi master of
python/maizedem/cosim.py (issue 32, item 4): 0.2 s simulated, well under a second of wall time.

Checked: the SSP passes fmpy's SSP 1.0 schema validation; the coupling is the scheme's (the load
torque MaizeDrive held over [t_k, t_k + h] is exactly minus the roller torque the plant reported
at t_k, the plant turned its roller at the drive's speed of t_k); the roller speed dips at the
first contact and recovers before the next knife; the energy bookkeeping: the drive work
delivered to the load equals the plant's Δ(kinetic + bond + contact) + dissipated energy within
1 % at h = 0.5 ms. The 1 % is the sum of what the two parts are measured to contribute, doubled:
the Jacobi coupling error (drive work vs the plant's own roller work: 0.19 % at 0.5 ms, 0.37 % at
1 ms, first order in h, checked below) and the engine's own balance on this scenario (roller work
vs its energy change: 0.13 %).
"""

import sys
import pathlib

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "python"))
from maizedem import cosim  # noqa: E402

STOP = 0.2
H = 5e-4


@pytest.fixture(scope="module")
def ssp(fmu_paths, tmp_path_factory):
    d = tmp_path_factory.mktemp("ssp")
    return cosim.write_ssp(d / "RollerDrive.ssp", fmu_paths["MaizeDrive"], fmu_paths["MaizeLab"],
                           drive_parameters={"initial_speed": 400.0 / cosim.RPM})


@pytest.fixture(scope="module")
def rec(ssp):
    return cosim.run(ssp, STOP, H, progress=False)


def test_the_ssp_is_valid_ssp_1_0_and_couples_speed_and_torque(ssp):
    ssd = read_ssd(str(ssp), validate=True)  # raises on a schema violation
    assert ssd.version == "1.0"
    names = {e.name: e.source for e in ssd.system.elements}
    assert names == {"Drive": "resources/MaizeDrive.fmu", "Plant": "resources/MaizeLab.fmu"}
    links = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    assert links == {("Drive", "roller_speed", "Plant", "input_1"), ("Plant", "probe_1", "Drive", "load_torque")}
    assert cosim.linear_transformations(ssp) == {("Plant", "probe_1", "Drive", "load_torque"): (-1.0, 0.0)}
    plant = next(e for e in ssd.system.elements if e.name == "Plant")
    params = {p.name: p.value for b in plant.parameterBindings for s in b.parameterValues for p in s.parameters}
    assert params == {"Plant.scenario": "resources/roller_pinch.toml"}


def test_the_coupling_is_jacobi(rec):
    load_seen = rec["Drive.load_torque_applied"][1:]  # held over step k, read after it
    reported = rec["Plant.probe_1"][:-1]               # the plant's roller torque at t_k
    assert np.array_equal(load_seen, -reported), "the drive holds exactly -roller_torque(t_k) over [t_k, t_k+h]"
    assert np.array_equal(rec["Plant.input_1"], rec["Drive.roller_speed"]), "the plant turns at the drive's speed of t_k"
    assert np.max(np.abs(reported)) > 10.0, "the plant did load the drive"


def test_the_roller_speed_dips_at_the_first_contact_and_recovers(rec):
    s = cosim.summary(rec)
    print(s)
    assert s["setpoint_rpm"] == pytest.approx(400.0)
    t = rec["t"]
    rpm = rec["Drive.roller_speed_rpm"]
    load = -rec["Plant.probe_1"]
    # untouched before the first knife reaches the chain (about 34 degrees at 400 rpm = 14 ms)
    assert 0.010 < s["first_contact_s"] < 0.018
    assert np.all(np.abs(rpm[t < s["first_contact_s"]] - 400.0) < 1e-6)
    # the dip: more than 1 % of the set-point, during or just after the contact
    assert s["dip_rpm"] > 4.0
    assert s["first_contact_s"] < s["min_speed_s"] < s["first_contact_end_s"] + 0.005
    # recovered to within 0.1 % before the second knife's contact starts
    second = s["first_contact_end_s"] + np.argmax(load[t > s["first_contact_end_s"]] > 1e-9) * H
    before = (t > second - 0.002) & (t < second)
    assert np.all(np.abs(rpm[before] - 400.0) < 0.4), rpm[before]
    assert s["wall_s"] < 30.0


def test_energy_bookkeeping_drive_work_is_plant_energy_change(rec):
    s = cosim.summary(rec)
    assert s["drive_load_work_J"] > 10.0
    assert abs(s["relative_gap"]) < 0.01, s
    # inside the drive the balance is the integrator's: motor work = load work + friction + dKE
    assert np.max(np.abs(rec["Drive.energy_residual"])) < 1e-8 * rec["Drive.motor_mechanical_energy"][-1]
    # the energy curves agree at every communication point, not only at the end
    e = cosim.plant_energy(rec) - cosim.plant_energy(rec)[0]
    w = rec["Drive.load_work"] - rec["Drive.load_work"][0]
    assert np.max(np.abs(w - e)) < 0.02 * e[-1]


def test_the_coupling_error_shrinks_with_the_communication_step(ssp):
    gaps = []
    for h in (1e-3, 5e-4):
        r = cosim.run(ssp, STOP, h, progress=False)
        s = cosim.summary(r)
        gaps.append((s["drive_load_work_J"] - s["plant_roller_work_J"]) / s["plant_roller_work_J"])
    print("drive work vs plant roller work at h = 1 ms, 0.5 ms:", gaps)
    assert abs(gaps[1]) < 0.7 * abs(gaps[0]), gaps
    assert abs(gaps[1]) < 0.005
