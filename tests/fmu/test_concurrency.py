"""Many MaizeLab instances at once do not interfere (issue 33, item 4): ten instances of nine
scenarios (the built-in verification cases and a stalk compression), stepped concurrently
in Python threads (fmpy's ctypes calls release the GIL), give outputs bit-identical to the
same scenario run alone; with the FMU's `threads` parameter at 1 and at its default (0, one
per core)."""

import threading

import numpy as np
import pytest

CASES = [
    ("cantilever", {}),
    ("cantilever", {"overrides": "bond_class.beam.youngs_modulus=2e9"}),  # the same scenario twice
    ("cantilever_stubby", {}),
    ("axial_bar", {}),
    ("torsion_bar", {}),
    ("tensile_break", {}),
    ("hertz_impact", {}),
    ("incline", {}),
    ("rigid_rotation", {}),
    ("SC?internode=4", {}),
]
STEPS = 30


def start(inst, vr, scenario, params, threads):
    inst.setupExperiment(startTime=0.0)
    inst.setString([vr["scenario"]], [scenario])
    for k, v in params.items():
        inst.setString([vr[k]], [v])
    if threads is not None:
        inst.setInteger([vr["threads"]], [threads])
    inst.enterInitializationMode()
    dt = inst.getReal([vr["dt_used"]])[0]
    inst.exitInitializationMode()
    # communication steps of a few sub-steps (the stalk) or a few tens (the small cases)
    return (3.5 if scenario.startswith("SC") else 20.5) * dt


def real_outputs(md):
    return [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]


def step_all(inst, md, h, barrier=None):
    reals = [v.valueReference for v in real_outputs(md)]
    ints = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Integer"]
    out = []
    if barrier is not None:
        barrier.wait()
    for k in range(STEPS):
        inst.doStep(k * h, h)
        out.append((np.array(inst.getReal(reals)).view(np.uint64), np.array(inst.getInteger(ints))))
    return out


@pytest.mark.parametrize("threads", [1, None], ids=["threads=1", "threads=default"])
def test_instances_in_threads_match_runs_alone(threads, make, md, vr):
    alone = []
    for scenario, params in CASES:
        inst = make(name=f"alone-{scenario}")
        h = start(inst, vr, scenario, params, threads)
        alone.append(step_all(inst, md, h))
        inst.free()
    insts = [make(name=f"together-{k}-{s}") for k, (s, _) in enumerate(CASES)]
    hs = [start(i, vr, s, p, threads) for i, (s, p) in zip(insts, CASES)]
    barrier = threading.Barrier(len(insts))
    results, errors = [None] * len(insts), []

    def work(k):
        try:
            results[k] = step_all(insts[k], md, hs[k], barrier)
        except Exception as e:  # reported below, with the case
            errors.append((CASES[k], repr(e)))
            barrier.abort()

    workers = [threading.Thread(target=work, args=(k,)) for k in range(len(insts))]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert not errors, errors
    assert len(insts) >= 8 and len({s for s, _ in CASES}) >= 8
    for (scenario, params), got, ref in zip(CASES, results, alone):
        last = ref[-1][0].view(np.float64)
        physics = [x for x, v in zip(last, real_outputs(md)) if v.name != "engine_time"]
        assert any(x != 0.0 for x in physics), f"{scenario}: the run must do something"
        for k, ((gr, gi), (rr, ri)) in enumerate(zip(got, ref)):
            assert np.array_equal(gr, rr) and np.array_equal(gi, ri), \
                f"{scenario} {params}: step {k} differs when run beside the others"
    # the two cantilevers differ (the overrides reached their own instance only)
    assert not np.array_equal(results[0][-1][0], results[1][-1][0])
