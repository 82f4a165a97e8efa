"""The `threads` parameter of MaizeLab.fmu through fmpy: 1 (default), 2 and 0 (one per core)
give bit-identical outputs on the first sub-steps of a stalk compression (thousands of
spheres and bonds, so the work is split between threads), a negative count is refused, and a
count set on a built instance takes effect without a rebuild (fmu/README.md, variable 7)."""

import numpy as np
from fmpy import simulate_fmu

from fmi_status import ERROR, status_of  # noqa: E402

OUTPUTS = ["tool_force", "kinetic_energy", "bond_energy", "contact_energy", "dissipated_energy", "engine_time"]
SCENARIO = "SC?internode=4"
SUBSTEPS = 600


def run(fmu_path, dt, threads):
    start = {"scenario": SCENARIO}
    if threads is not None:
        start["threads"] = threads
    return simulate_fmu(str(fmu_path), start_values=start, stop_time=SUBSTEPS * dt, output_interval=100 * dt, output=OUTPUTS)


def test_default_is_every_core_and_counts_give_the_same_bits(fmu_path, md, make, vr):
    threads = next(v for v in md.modelVariables if v.name == "threads")
    assert (threads.causality, threads.variability, threads.start) == ("parameter", "fixed", "1")
    info = make()
    info.setupExperiment(startTime=0.0)
    info.setString([vr["scenario"]], [SCENARIO])
    info.enterInitializationMode()
    dt = info.getReal([vr["dt_used"]])[0]
    particles, bonds = info.getInteger([vr["particle_count"], vr["bond_count"]])
    info.free()
    assert particles > 1000 and bonds > 1000, "a world big enough to be split between threads"
    one = run(fmu_path, dt, 1)
    assert one["tool_force"][-1] > 0.0 and one["contact_energy"][-1] > 0.0, "the tool must load the stalk"
    for count in (2, 0, None):
        other = run(fmu_path, dt, count)
        for name in OUTPUTS:
            assert np.array_equal(other[name], one[name]), f"threads={count}: {name} differs from one thread"


def test_negative_threads_are_refused_and_a_built_run_switches(make, vr):
    inst = make()
    assert status_of(inst.setInteger, [vr["threads"]], [-1]) == ERROR
    assert inst.logged("threads = -1 rejected", ">= 0", status=ERROR)
    inst.reset()
    inst.setupExperiment(startTime=0.0)
    inst.setString([vr["scenario"]], ["tensile_break"])
    inst.enterInitializationMode()
    # the run is built now: the count applies to it without a rebuild
    inst.setInteger([vr["threads"]], [1])
    assert inst.getInteger([vr["threads"]]) == [1]
    inst.exitInitializationMode()
    inst.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-6)
    assert inst.getReal([vr["engine_time"]])[0] > 0.0
