"""VTK output of MaizeLab.fmu through fmpy: the parameters vtk_path (file stem) and vtk_every.

Frame k is <vtk_path>_<k>_particles.vtk and <vtk_path>_<k>_bonds.vtk, k = 0 at the end of
initialisation mode, then one per vtk_every fmi2DoSteps (see fmu/README.md, "VTK output").

Run: .venv/bin/python -m pytest tests/fmu   (builds the FMU first; see conftest.py)
"""

import math

from fmpy import simulate_fmu

from fmi_status import ERROR, status_of  # noqa: E402


def read_vtk(path):
    """(title, POINTS count, LINES count or None, points) of a legacy ASCII VTK file."""
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# vtk DataFile"), path
    i = next(k for k, l in enumerate(lines) if l.startswith("POINTS "))
    n = int(lines[i].split()[1])
    points = [tuple(float(x) for x in l.split()) for l in lines[i + 1 : i + 1 + n]]
    bonds = next((int(l.split()[1]) for l in lines if l.startswith("LINES ")), None)
    return lines[1], n, bonds, points


def frame_time(title):
    return float(title.rsplit("t=", 1)[1])


def test_cantilever_writes_vtk_frames_that_agree_with_the_outputs(fmu_path, make, vr, tmp_path):
    # the run's sizes and length, from an instance in initialisation mode
    info = make()
    info.setupExperiment(startTime=0.0)
    info.setString([vr["scenario"]], ["cantilever"])
    info.enterInitializationMode()
    duration = info.getReal([vr["duration"]])[0]
    particles, bonds = info.getInteger([vr["particle_count"], vr["bond_count"]])
    info.free()
    assert (particles, bonds) == (11, 10)

    stem = tmp_path / "missing" / "dir" / "sc"  # parent directories do not exist yet
    steps, every = 50, 5
    res = simulate_fmu(
        str(fmu_path),
        start_values={"scenario": "cantilever", "vtk_path": str(stem), "vtk_every": every},
        stop_time=duration,
        output_interval=duration / steps,
        output=["probe_1", "engine_time"],
    )
    assert math.isclose(res["time"][-1], duration, rel_tol=1e-9)

    frames = steps // every
    written = sorted(p.name for p in stem.parent.iterdir())
    expected = sorted(f"sc_{k}_{w}.vtk" for k in range(frames + 1) for w in ("particles", "bonds"))
    assert written == expected

    title0, n0, _, p0 = read_vtk(stem.parent / "sc_0_particles.vtk")
    assert n0 == particles
    assert frame_time(title0) == 0.0
    for k in range(frames + 1):
        _, n, _, _ = read_vtk(stem.parent / f"sc_{k}_particles.vtk")
        _, nb, lines, _ = read_vtk(stem.parent / f"sc_{k}_bonds.vtk")
        assert n == particles and nb == particles and lines == bonds, k

    # the last frame is the state at t = duration: the tip moved by the tip-deflection probe
    title, _, _, p_end = read_vtk(stem.parent / f"sc_{frames}_particles.vtk")
    assert math.isclose(frame_time(title), duration, rel_tol=1e-9)
    assert math.isclose(frame_time(title), float(res["engine_time"][-1]), rel_tol=1e-12)
    tip = particles - 1
    moved = math.dist(p_end[tip], p0[tip])
    probe = float(res["probe_1"][-1])
    assert probe > 1e-6
    assert math.isclose(moved, probe, rel_tol=1e-9), (moved, probe)
    assert p_end[tip][1] < p0[tip][1]  # bent downwards under the -y tip load
    assert p_end[0] == p0[0]  # the clamped root
    # a middle frame shows the tip on its way (frame 5 after step 25)
    _, _, _, p_mid = read_vtk(stem.parent / "sc_5_particles.vtk")
    k_mid = 5 * every
    assert math.isclose(math.dist(p_mid[tip], p0[tip]), float(res["probe_1"][k_mid]), rel_tol=1e-9)


def test_unwritable_vtk_path_is_an_error_naming_the_path(make, vr, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    stem = blocker / "sub" / "sc"
    inst = make()
    inst.setupExperiment(startTime=0.0)
    inst.setString([vr["vtk_path"]], [str(stem)])
    inst.enterInitializationMode()
    assert status_of(inst.exitInitializationMode) == ERROR
    assert inst.logged("fmi2ExitInitializationMode", str(stem), "cannot create the directory", status=ERROR)
    assert not any(s == 4 for s, _, _ in inst.messages), "no fmi2Fatal (panic)"
    # the instance is in state error; a reset one runs (without VTK: the default)
    inst.reset()
    inst.setupExperiment(startTime=0.0)
    inst.enterInitializationMode()
    assert inst.getString([vr["vtk_path"]]) == [b""]
    inst.exitInitializationMode()
    inst.doStep(0.0, 1e-3)


def test_vtk_every_below_one_is_refused_when_set(make, vr):
    inst = make()
    for bad in [0, -1]:
        assert status_of(inst.setInteger, [vr["vtk_every"]], [bad]) == ERROR
        assert inst.logged(f"vtk_every = {bad} rejected", ">= 1", status=ERROR)
        inst.reset()
    inst.setInteger([vr["vtk_every"]], [4])
    inst.setupExperiment(startTime=0.0)
    inst.enterInitializationMode()
    assert inst.getInteger([vr["vtk_every"]]) == [4]


def test_vtk_parameters_in_the_model_description(md):
    by = {v.name: v for v in md.modelVariables}
    p, e = by["vtk_path"], by["vtk_every"]
    assert (p.type, p.causality, p.variability, p.start) == ("String", "parameter", "fixed", "")
    assert (e.type, e.causality, e.variability, e.start) == ("Integer", "parameter", "fixed", "1")
    for n in ["particle_count", "bond_count"]:
        assert (by[n].type, by[n].causality) == ("Integer", "calculatedParameter")
