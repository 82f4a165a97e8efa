"""Long runs through the FMU (issue 33, item 5): a million communication steps without memory
growth, and the FMU state serialised and restored into a new instance every 1000 steps,
continuing bit-identically. The engine-level 10⁷-step energy check is core/tests/long_runs.rs.

The figures are printed (``pytest -s tests/fmu/test_long_run.py``)."""

import time

import numpy as np
import pytest

from test_concurrency import real_outputs, start


def rss_kib():
    """Resident set size of this process (KiB), from /proc."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


STEPS = 1_000_000
SAMPLE_EVERY = 100_000
# After the first sample (the warm-up: the engine's buffers are allocated at
# exitInitializationMode, Python's caches fill) the resident set may not grow by more than this
# over the remaining 900 000 steps: 4 bytes a step would already be 3.5 MiB.
GROWTH_LIMIT_KIB = 256


def test_a_million_communication_steps_do_not_grow_memory(make, md, vr):
    inst = make()
    dt = start(inst, vr, "cantilever", {}, 1) / 20.5
    h = dt  # one sub-step per communication step: the cheapest step, the most calls
    tip = vr["engine_time"]
    samples = []
    t0 = time.perf_counter()
    t = 0.0
    do_step = inst.slave.fmi2DoStep
    component = inst.slave.component
    for k in range(STEPS):
        status = do_step(component, t, h, 1)
        if status != 0:
            raise AssertionError(f"fmi2DoStep returned {status} at step {k}")
        t += h
        if (k + 1) % SAMPLE_EVERY == 0:
            samples.append(rss_kib())
    wall = time.perf_counter() - t0
    engine_time = inst.getReal([tip])[0]
    growth = max(samples[1:]) - samples[0]
    print(
        f"\n{STEPS} communication steps of the cantilever in {wall:.1f} s ({1e6 * wall / STEPS:.1f} µs each); "
        f"VmRSS every {SAMPLE_EVERY} steps (KiB): {samples}; growth after the warm-up {growth} KiB"
    )
    assert engine_time == pytest.approx(STEPS * h, rel=1e-9)
    assert growth <= GROWTH_LIMIT_KIB, f"resident set grew by {growth} KiB over {STEPS} steps: {samples}"


HOP = 1000
HOPS = 5


@pytest.mark.parametrize("scenario", ["cantilever", "hertz_impact", "incline", "tensile_break"])
def test_state_restored_every_thousand_steps_continues_bit_identically(scenario, make, md, vr):
    """Straight: 5000 steps. Hopping: every 1000 steps the state is serialised, a new instance
    is instantiated, deserialises and sets it, and carries on; the old one is freed. Every
    Real output equals the straight run's bit for bit at every 1000 steps."""
    reals = [v.valueReference for v in real_outputs(md)]
    straight = make()
    h = start(straight, vr, scenario, {}, 1)
    hopping = make()
    start(hopping, vr, scenario, {}, 1)
    t = 0.0
    for hop in range(HOPS):
        for _ in range(HOP):
            straight.doStep(t, h)
            hopping.doStep(t, h)
            t += h
        want = np.array(straight.getReal(reals)).view(np.uint64)
        blob = hopping.serializeFMUstate(hopping.getFMUstate())
        nxt = make()
        start(nxt, vr, scenario, {}, 1)
        nxt.setFMUstate(nxt.deSerializeFMUstate(blob))
        hopping.free()
        hopping = nxt
        got = np.array(hopping.getReal(reals)).view(np.uint64)
        assert (got == want).all(), f"{scenario}: outputs differ after {HOP * (hop + 1)} steps"
    # and the restored instance steps on exactly as the straight one
    straight.doStep(t, h)
    hopping.doStep(t, h)
    assert (np.array(straight.getReal(reals)).view(np.uint64) == np.array(hopping.getReal(reals)).view(np.uint64)).all()
