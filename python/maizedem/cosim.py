"""Co-simulation of MaizeDrive (the stalk-roller drivetrain) with a plant FMU, through an SSP file.

    python -m maizedem.cosim [--stop 0.2] [--step 5e-4] [--out out/cosim] [--fmu-dir out/fmu]

1. ``write_ssp`` writes an SSP 1.0 archive (``SystemStructure.ssd`` + the FMUs and the plant's
   scenario under ``resources/``): component ``Drive`` (MaizeDrive.fmu) and ``Plant``
   (MaizeLab.fmu running ``roller_pinch.toml`` until the MaizeHeaderRow FMU exists), two
   connections, ``Drive.roller_speed -> Plant.input_1`` (the roller's angular velocity input) and
   ``Plant.probe_1 -> Drive.load_torque`` with a ``LinearTransformation factor="-1"`` (the plant
   reports the particles' reaction torque on the roller, negative while they resist; the drive
   takes the load torque positive opposing rotation), and the parameters as inline
   ``ParameterBindings`` (the plant's ``scenario`` is a path inside the archive).
2. ``run`` is the master: it reads the SSP with fmpy's ``fmpy.ssp.ssd.read_ssd`` (which checks it
   against the SSP 1.0 schema), instantiates every component with fmpy's ``FMU2Slave``, applies
   the bindings (String parameters too) and steps with a **fixed communication step, Jacobi**:
   at each communication point t_k every output is read, every connection (with its linear
   transformation) sets its input, then every FMU steps from t_k to t_k + h. So the load torque
   MaizeDrive holds over [t_k, t_k+h] is exactly minus the roller torque the plant reported at t_k
   (the drive's ``load_torque_applied`` output), and the plant turns its roller at the drive's
   speed of t_k over the same step. The first inputs are the outputs after initialisation.

Why our own master: fmpy 0.3.32's ``fmpy.ssp.simulation.simulate_ssp`` reads the same file but
applies neither the SSD's ParameterBindings (only a ``parameter_set`` argument, and its
``set_value`` has no String, so the plant's ``scenario`` cannot be set) nor a connection's
LinearTransformation (its reader looks for ``ssd:LinearTransformation``; the SSP 1.0 schema has
it as ``ssc:LinearTransformation``, which is what this file writes and ``linear_transformations``
reads), and it starts every connector at 0. Its scheme is Jacobi too.

No physics here: the drive and the plant are the FMUs; this file moves numbers between them.
"""

import argparse
import pathlib
import shutil
import tempfile
import time as wallclock
import zipfile
from xml.sax.saxutils import escape, quoteattr

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.ssp.ssd import read_ssd

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENARIO = REPO / "tests" / "fmu" / "scenarios" / "roller_pinch.toml"
RPM = 30.0 / np.pi  # rpm per rad/s

# Connections: (start element, start connector, end element, end connector, factor).
CONNECTIONS = [
    ("Drive", "roller_speed", "Plant", "input_1", 1.0),
    ("Plant", "probe_1", "Drive", "load_torque", -1.0),
]

# What the master records of each component (besides the connectors).
RECORD = {
    "Drive": ["roller_speed", "roller_speed_rpm", "drive_torque", "motor_torque", "load_torque_applied",
              "load_work", "motor_mechanical_energy", "motor_electrical_energy", "friction_loss",
              "shaft_kinetic_energy", "energy_residual", "speed_setpoint"],
    "Plant": ["probe_1", "probe_2", "probe_3", "kinetic_energy", "bond_energy", "contact_energy",
              "dissipated_energy", "engine_time", "input_1"],
}


# MaizeDrive + MaizeHeaderRow (the row unit, issue 32 item 3): the drive turns both stalk rollers
# (`stalk_roller_speed` is in rpm) and carries the left roller's resisting torque (+ = against its
# spin: the drive's load_torque sign, so no transformation); the right roller's drive is taken as
# ideal (it follows its input exactly).
HEADER_ROW_CONNECTIONS = [
    ("Drive", "roller_speed_rpm", "Plant", "stalk_roller_speed", 1.0),
    ("Plant", "roller_left_torque", "Drive", "load_torque", 1.0),
]
HEADER_ROW_RECORD = {
    "Drive": RECORD["Drive"],
    "Plant": ["stalk_roller_speed", "roller_left_torque", "roller_right_torque", "chopper_torque", "ear_force",
              "ear_speed", "work_roller_left", "kinetic_energy", "potential_energy", "dissipated_energy",
              "engine_time", "detached", "broken_bonds"],
}
# The cheap plant for a short coupled run: the stalk fixed (only shank and ear move), not settled.
HEADER_ROW_RIGID = {"options": "stalk=rigid", "settle": False}


def write_header_row_ssp(path, drive_fmu, header_row_fmu, plant_parameters=HEADER_ROW_RIGID, drive_parameters=None):
    """Write the SSP archive `path` coupling MaizeDrive with MaizeHeaderRow (no scenario file:
    the plant is the row unit; its options are parameters); returns its path."""
    return write_ssp(path, drive_fmu, header_row_fmu, scenario=None,
                     drive_parameters={"initial_speed": 400.0 / RPM, **(drive_parameters or {})},
                     plant_parameters=plant_parameters, connections=HEADER_ROW_CONNECTIONS)


def _connectors(md):
    """The (name, kind, type) of every input and output of a model description."""
    out = []
    for v in md.modelVariables:
        if v.causality in ("input", "output") and v.type in ("Real", "Integer", "Boolean"):
            out.append((v.name, v.causality, v.type))
    return out


def _parameter(name, value):
    if isinstance(value, str):
        el = f"<ssv:String value={quoteattr(value)}/>"
    elif isinstance(value, bool):
        el = f'<ssv:Boolean value="{str(value).lower()}"/>'
    elif isinstance(value, int):
        el = f'<ssv:Integer value="{value}"/>'
    else:
        el = f'<ssv:Real value="{float(value)!r}"/>'
    return f"              <ssv:Parameter name={quoteattr(name)}>{el}</ssv:Parameter>"


def write_ssp(path, drive_fmu, plant_fmu, scenario=SCENARIO, drive_parameters=None, plant_parameters=None,
              connections=CONNECTIONS):
    """Write the SSP archive `path` coupling MaizeDrive and the plant; returns its path.

    drive_parameters / plant_parameters: {name: value} bound to the components (with a
    `scenario` file, the plant's ``scenario`` is set to its path inside the archive; pass
    scenario=None for a plant without one). connections: (start element, start connector, end
    element, end connector, factor) rows, the default for MaizeLab's input_1 / probe_1 (another
    plant FMU, e.g. MaizeHeaderRow, names its own connectors)."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    drive_parameters = dict(drive_parameters or {})
    plant_parameters = dict(plant_parameters or {})
    if scenario is not None:
        scenario = pathlib.Path(scenario)
        plant_parameters = {"scenario": f"resources/{scenario.name}", **plant_parameters}
    comps = []
    for name, fmu, params in (("Drive", drive_fmu, drive_parameters), ("Plant", plant_fmu, plant_parameters)):
        md = read_model_description(str(fmu))
        conns = "\n".join(
            f'        <ssd:Connector name={quoteattr(n)} kind="{k}"><ssc:{t}/></ssd:Connector>'
            for n, k, t in _connectors(md)
        )
        pars = "\n".join(_parameter(f"{name}.{k}", v) for k, v in params.items())
        comps.append(f"""    <ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" source="resources/{pathlib.Path(fmu).name}">
      <ssd:Connectors>
{conns}
      </ssd:Connectors>
      <ssd:ParameterBindings>
        <ssd:ParameterBinding>
          <ssd:ParameterValues>
            <ssv:ParameterSet version="1.0" name="{name}">
              <ssv:Parameters>
{pars}
              </ssv:Parameters>
            </ssv:ParameterSet>
          </ssd:ParameterValues>
        </ssd:ParameterBinding>
      </ssd:ParameterBindings>
    </ssd:Component>""")
    links = []
    for a, ca, b, cb, factor in connections:
        lt = "" if factor == 1.0 else f'<ssc:LinearTransformation factor="{factor!r}" offset="0.0"/>'
        links.append(f'      <ssd:Connection startElement="{a}" startConnector="{ca}" endElement="{b}" endConnector="{cb}">{lt}</ssd:Connection>'
                     if lt else
                     f'      <ssd:Connection startElement="{a}" startConnector="{ca}" endElement="{b}" endConnector="{cb}"/>')
    ssd = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="RollerDrive"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssd:System name="RollerDrive" description={quoteattr("MaizeDrive (stalk-roller drivetrain) turning the roller of a plant FMU; the plant's roller torque loads the drive")}>
  <ssd:Elements>
{chr(10).join(comps)}
  </ssd:Elements>
  <ssd:Connections>
{chr(10).join(links)}
  </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="0.2"/>
  <ssd:Annotations>
    <ssc:Annotation type="org.maizedem.master">
      <master xmlns="">{escape("python -m maizedem.cosim: fixed communication step, Jacobi (every FMU steps from the outputs of t_k)")}</master>
    </ssc:Annotation>
  </ssd:Annotations>
</ssd:SystemStructureDescription>
"""
    tmp = path.with_suffix(".ssp.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        z.write(drive_fmu, f"resources/{pathlib.Path(drive_fmu).name}")
        z.write(plant_fmu, f"resources/{pathlib.Path(plant_fmu).name}")
        if scenario is not None:
            z.write(scenario, f"resources/{scenario.name}")
    tmp.replace(path)
    return path


def linear_transformations(ssp):
    """{(startElement, startConnector, endElement, endConnector): (factor, offset)} of the
    connections of the SSP's top system that carry an ``ssc:LinearTransformation`` (read here:
    fmpy 0.3.32's read_ssd looks for it in the ssd namespace, where the schema does not put it,
    so it never sees one)."""
    import xml.etree.ElementTree as ET

    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
    with zipfile.ZipFile(ssp) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    out = {}
    for c in root.findall("ssd:System/ssd:Connections/ssd:Connection", ns):
        lt = c.find("ssc:LinearTransformation", ns)
        if lt is not None:
            key = (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
            out[key] = (float(lt.get("factor", 1.0)), float(lt.get("offset", 0.0)))
    return out


class Component:
    """One FMU of the SSP, instantiated with fmpy."""

    def __init__(self, element, root, start_time):
        self.name = element.name
        self.unzip = extract(str(root / element.source))
        self.md = read_model_description(str(root / element.source))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=start_time)
        for binding in element.parameterBindings:
            for pset in binding.parameterValues:
                for p in pset.parameters:
                    name = p.name[len(self.name) + 1:] if p.name.startswith(self.name + ".") else p.name
                    value = p.value
                    if p.type == "String" and name == "scenario" and not pathlib.Path(value).is_absolute():
                        value = str(root / value)  # a path inside the SSP
                    self.set(name, value, p.type)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def set(self, name, value, type_=None):
        v = self.vars[name]
        t = type_ or v.type
        if t == "Real":
            self.fmu.setReal([v.valueReference], [float(value)])
        elif t == "Integer":
            self.fmu.setInteger([v.valueReference], [int(value)])
        elif t == "Boolean":
            self.fmu.setBoolean([v.valueReference], [str(value).lower() in ("1", "true")])
        elif t == "String":
            self.fmu.setString([v.valueReference], [str(value)])
        else:
            raise ValueError(f"{self.name}.{name}: type {t} not supported")

    def get(self, name):
        v = self.vars[name]
        if v.type == "Real":
            return self.fmu.getReal([v.valueReference])[0]
        if v.type == "Integer":
            return float(self.fmu.getInteger([v.valueReference])[0])
        if v.type == "Boolean":
            return float(self.fmu.getBoolean([v.valueReference])[0])
        raise ValueError(f"{self.name}.{name}: type {v.type} not recorded")

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzip, ignore_errors=True)


def run(ssp, stop_time=0.2, step=5e-4, progress=True, record=RECORD):
    """Run the SSP with the Jacobi master at the fixed communication step `step` (s).

    record: {component: [variable, ...]} to record at every communication point.
    Returns {"t": times, "Drive.x": values, "Plant.y": values, ...} (NumPy arrays; row k is the
    communication point t_k, inputs as set for the step that starts there; the last row has the
    inputs of the last step) and the wall time in "wall_s"."""
    ssd = read_ssd(str(ssp))  # validates against the SSP 1.0 schema
    root = pathlib.Path(tempfile.mkdtemp(prefix="maizedem-ssp-"))
    with zipfile.ZipFile(ssp) as z:
        z.extractall(root)
    comps = {}
    try:
        for e in ssd.system.elements:
            comps[e.name] = Component(e, root, 0.0)
        transforms = linear_transformations(ssp)
        links = []
        for c in ssd.system.connections:
            f, o = transforms.get((c.startElement, c.startConnector, c.endElement, c.endConnector), (1.0, 0.0))
            links.append((comps[c.startElement], c.startConnector, comps[c.endElement], c.endConnector, f, o))
        n = int(round(stop_time / step))
        names = [(c, v) for c in comps for v in record.get(c, [])]
        rec = {f"{c}.{v}": np.empty(n + 1) for c, v in names}
        t = np.arange(n + 1) * step
        t0 = wallclock.perf_counter()
        for k in range(n + 1):
            # Jacobi: every input of the step from t_k is an output at t_k
            values = [(b, cb, f * a.get(ca) + o) for a, ca, b, cb, f, o in links]
            for b, cb, x in values:
                b.set(cb, x)
            for c, v in names:
                rec[f"{c}.{v}"][k] = comps[c].get(v)
            if k == n:
                break
            for comp in comps.values():
                status = comp.fmu.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
                if status not in (0, None):
                    raise RuntimeError(f"{comp.name}: fmi2DoStep at t = {k * step} s returned {status}")
            if progress and (k + 1) % max(1, n // 10) == 0:
                print(f"  cosim: t = {(k + 1) * step:.4f} s of {stop_time} s "
                      f"({wallclock.perf_counter() - t0:.1f} s wall)", flush=True)
        rec["t"] = t
        rec["wall_s"] = wallclock.perf_counter() - t0
        return rec
    finally:
        for comp in comps.values():
            comp.free()
        shutil.rmtree(root, ignore_errors=True)


def plant_energy(rec):
    """The plant's kinetic + bond + contact + dissipated energy at each communication point (J)."""
    return rec["Plant.kinetic_energy"] + rec["Plant.bond_energy"] + rec["Plant.contact_energy"] + rec["Plant.dissipated_energy"]


def plot(rec, path, setpoint_rpm=None):
    """Roller speed, torques and energies against time, to `path` (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = rec["t"] * 1e3
    fig, ax = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    ax[0].plot(t, rec["Drive.roller_speed_rpm"], label="roller speed (MaizeDrive)")
    ax[0].plot(t, rec["Drive.speed_setpoint"] * RPM, "k--", lw=0.8, label="set-point")
    ax[0].set_ylabel("rpm")
    ax[0].legend(loc="lower right")
    ax[1].plot(t, -rec["Plant.probe_1"], label="load torque reported by the plant (-roller_torque)")
    ax[1].plot(t, rec["Drive.drive_torque"], label="drive torque on the roller shaft")
    ax[1].set_ylabel("N·m")
    ax[1].legend(loc="upper right")
    ax[2].plot(t, rec["Drive.load_work"], label="drive work delivered to the load (MaizeDrive)")
    ax[2].plot(t, plant_energy(rec) - plant_energy(rec)[0], "--", label="plant Δ(kinetic + bond + contact) + dissipated")
    ax[2].set_ylabel("J")
    ax[2].set_xlabel("time (ms)")
    ax[2].legend(loc="upper left")
    fig.suptitle("MaizeDrive + MaizeLab (roller_pinch): Jacobi, h = %.2g ms" % (1e3 * (rec["t"][1] - rec["t"][0])))
    fig.tight_layout()
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def summary(rec):
    """Figures of a run: speed dip at the first contact, recovery, energies."""
    rpm = rec["Drive.roller_speed_rpm"]
    sp = rec["Drive.speed_setpoint"][0] * RPM
    load = -rec["Plant.probe_1"]
    first = int(np.argmax(np.abs(load) > 1e-9))
    # the first contact lasts until the load is back to zero
    end = first + int(np.argmax(np.abs(load[first:]) <= 1e-9))
    k_min = first + int(np.argmin(rpm[first:end + 1 + int(0.01 / (rec["t"][1] - rec["t"][0]))]))
    w_drive = rec["Drive.load_work"][-1] - rec["Drive.load_work"][0]
    e_plant = plant_energy(rec)[-1] - plant_energy(rec)[0]
    return {
        "setpoint_rpm": sp,
        "first_contact_s": rec["t"][first],
        "first_contact_end_s": rec["t"][end],
        "peak_load_torque_first_contact_Nm": float(np.max(load[first:end + 1])),
        "min_speed_rpm": float(rpm[k_min]),
        "min_speed_s": float(rec["t"][k_min]),
        "dip_rpm": float(sp - rpm[k_min]),
        "speed_at_end_rpm": float(rpm[-1]),
        "drive_load_work_J": float(w_drive),
        "plant_energy_change_J": float(e_plant),
        "plant_roller_work_J": float(rec["Plant.probe_2"][-1] - rec["Plant.probe_2"][0]),
        "relative_gap": float((w_drive - e_plant) / e_plant),
        "wall_s": rec["wall_s"],
    }


def header_row_summary(rec):
    """Figures of a MaizeDrive + MaizeHeaderRow run: speeds, the coupled torque and its work."""
    return {
        "roller_speed_min_rpm": float(np.min(rec["Drive.roller_speed_rpm"])),
        "roller_speed_end_rpm": float(rec["Drive.roller_speed_rpm"][-1]),
        "plant_roller_speed_end_rpm": float(rec["Plant.stalk_roller_speed"][-1]),
        "peak_roller_left_torque_Nm": float(np.max(np.abs(rec["Plant.roller_left_torque"]))),
        "drive_load_work_J": float(rec["Drive.load_work"][-1] - rec["Drive.load_work"][0]),
        "plant_roller_left_work_J": float(rec["Plant.work_roller_left"][-1] - rec["Plant.work_roller_left"][0]),
        "plant_engine_time_s": float(rec["Plant.engine_time"][-1]),
        "wall_s": rec["wall_s"],
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stop", type=float, default=0.2, help="simulated time (s)")
    ap.add_argument("--step", type=float, default=5e-4, help="communication step (s)")
    ap.add_argument("--out", default=str(REPO / "out" / "cosim"), help="directory of the SSP, plot and CSV")
    ap.add_argument("--fmu-dir", default=None, help="directory with MaizeDrive.fmu and MaizeLab.fmu (default: build them)")
    ap.add_argument("--plant", choices=["lab", "header_row"], default="lab",
                    help="lab: MaizeLab with roller_pinch.toml (default); header_row: MaizeHeaderRow (stalk=rigid, not settled)")
    a = ap.parse_args(argv)
    if a.fmu_dir is None:
        from maizedem import fmu
        fmu_dir = fmu.build().parent
    else:
        fmu_dir = pathlib.Path(a.fmu_dir)
    out = pathlib.Path(a.out)
    if a.plant == "header_row":
        ssp = write_header_row_ssp(out / "HeaderRowDrive.ssp", fmu_dir / "MaizeDrive.fmu", fmu_dir / "MaizeHeaderRow.fmu")
        print(f"SSP: {ssp}")
        rec = run(ssp, a.stop, a.step, record=HEADER_ROW_RECORD)
        cols = ["t"] + [k for k in rec if k not in ("t", "wall_s")]
        np.savetxt(out / "cosim_header_row.csv", np.column_stack([rec[c] for c in cols]), delimiter=",",
                   header=",".join(cols), comments="")
        print(f"csv: {out / 'cosim_header_row.csv'}")
        for k, v in header_row_summary(rec).items():
            print(f"  {k} = {v:.6g}")
        return
    ssp = write_ssp(out / "RollerDrive.ssp", fmu_dir / "MaizeDrive.fmu", fmu_dir / "MaizeLab.fmu",
                    drive_parameters={"initial_speed": 400.0 / RPM})
    print(f"SSP: {ssp}")
    rec = run(ssp, a.stop, a.step)
    png = plot(rec, out / "roller_speed.png")
    cols = ["t"] + [k for k in rec if k not in ("t", "wall_s")]
    np.savetxt(out / "cosim.csv", np.column_stack([rec[c] for c in cols]), delimiter=",", header=",".join(cols), comments="")
    print(f"plot: {png}\ncsv: {out / 'cosim.csv'}")
    for k, v in summary(rec).items():
        print(f"  {k} = {v:.6g}")


if __name__ == "__main__":
    main()
