"""Building and driving the MaizeLab FMU with fmpy."""

import pathlib
import subprocess

from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy import extract

REPO = pathlib.Path(__file__).resolve().parents[2]


def build(out_dir=REPO / "out" / "fmu"):
    """Build MaizeLab.fmu with the project's build command; returns its path. Cargo's
    progress goes to the terminal (a first release build takes minutes)."""
    print("building MaizeLab.fmu (cargo, release profile; minutes on a fresh checkout) ...", flush=True)
    cmd = ["cargo", "run", "--release", "-p", "maizedem-fmu", "--bin", "build-fmu", "--", str(out_dir)]
    r = subprocess.run(cmd, cwd=REPO, stdout=subprocess.PIPE, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"build-fmu failed (its messages are above):\n{r.stdout}")
    path = pathlib.Path(r.stdout.strip().splitlines()[-1])
    return path if path.is_absolute() else REPO / path


def parse_checks(text):
    """`checks` string of the FMU: 'var=expected:abs_tol;...' → [(var, expected, tol)]."""
    out = []
    for item in filter(None, text.split(";")):
        name, rest = item.split("=")
        expected, tol = rest.split(":")
        out.append((name, float(expected), float(tol)))
    return out


class ScenarioInfo:
    """What the FMU reports about a scenario after initialisation."""

    def __init__(self, fmu_path, scenario, start_values=None):
        md = read_model_description(str(fmu_path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        unzip = extract(str(fmu_path))
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName="info")
        slave.instantiate()
        try:
            slave.setupExperiment(startTime=0.0)
            slave.setString([vr["scenario"]], [scenario])
            for name, value in (start_values or {}).items():
                if isinstance(value, str):
                    slave.setString([vr[name]], [value])
                elif isinstance(value, int):
                    slave.setInteger([vr[name]], [value])
                else:
                    slave.setReal([vr[name]], [value])
            slave.enterInitializationMode()
            self.duration = slave.getReal([vr["duration"]])[0]
            self.dt = slave.getReal([vr["dt_used"]])[0]
            self.checks = parse_checks(slave.getString([vr["checks"]])[0].decode())
            self.probe_names = [p for p in slave.getString([vr["probe_names"]])[0].decode().split(";") if p]
            self.probe_units = [p for p in slave.getString([vr["probe_units"]])[0].decode().split(";") if p]
            self.input_names = [p for p in slave.getString([vr["input_names"]])[0].decode().split(";") if p]
            self.class_names = [p for p in slave.getString([vr["class_names"]])[0].decode().split(";") if p]
            slave.exitInitializationMode()
            slave.terminate()
        finally:
            slave.freeInstance()


def simulate(fmu_path, scenario, stop_time, samples=200, outputs=None, start_values=None, step_finished=None):
    """simulate_fmu on a scenario; returns the fmpy result array. `step_finished(time,
    recorder)` returning False ends the run after that sample (fmpy's callback)."""
    values = {"scenario": scenario}
    values.update(start_values or {})
    return simulate_fmu(str(fmu_path), start_values=values, stop_time=stop_time,
                        output_interval=stop_time / samples, output=outputs, step_finished=step_finished)
