"""The thesis's measurements (data/measurements.toml) as one dataset of the discrepancy
workflow: an adapter over `measured.metrics_table()` and `measured.spread()` (no copy of
a number). Each feature gets the curve phase it reads (PHASE) and a standard deviation over
the specimens:

- ED and EC: from the printed 95 % CI of the mean, sd = CI √n / t(0.975, n − 1) (Eq. 3.7
  inverted, data/measurements.toml's own `sd_derived` rule; n = 20 ears);
- CB F_max, DoP, φ: range over the 20 stalks / 4 (assumed: the range of 20 normal samples
  is about 3.7 sd);
- SC, LC, TB, DC (no spread printed but in figures): ASSUMED_COV × the value, assumed: a
  95 % CI radius of 14 % of the mean at n = 10 (the middle of the printed CI% of ED 12.7 %,
  CB φ 19 %, CB failure distance 10.7 %) is an sd of 0.14 √10 / 2.262 = 0.20 of the mean.
"""

import math

from .. import measured
from .dataset import Dataset, Experiment, Feature

ASSUMED_COV = 0.20
T975 = {9: 2.262, 19: 2.093}  # Student's t(0.975, n − 1)
N_SPECIMENS = {"SC": 10, "LC": 10, "TB": 10, "DC": 10, "CB": 20, "ED": 20, "EC": 20}

PHASE = {("SC", "F_kappa_0.75"): "end", ("SC", "work"): "whole",
         ("LC", "F_max"): "peak", ("LC", "F_constant"): "plateau", ("LC", "work"): "whole",
         ("TB", "F_max"): "peak", ("TB", "DoP"): "peak", ("TB", "F_ultimate"): "post_peak", ("TB", "work"): "whole",
         ("DC", "work"): "whole", ("CB", "F_max"): "peak", ("CB", "DoP"): "peak",
         ("CB", "phi_ultimate_over_peak"): "post_peak", ("ED", "F_detach"): "peak"}
EC_CASES = [("steel", "axial"), ("steel", "radial"), ("polyethylene", "axial"), ("polyethylene", "radial")]
DEFAULT_HELD_OUT = ["CB"]


def _sd(e, q, p, value):
    sp = measured.spread(e, q, p)
    n = N_SPECIMENS[e]
    if sp is None:
        return ASSUMED_COV * abs(value), f"assumed: {ASSUMED_COV:g} × the value (the thesis prints this spread only in a figure)"
    half = 0.5 * (sp["hi"] - sp["lo"])
    if "CI" in sp["kind"]:
        return half * math.sqrt(n) / T975[n - 1], f"from the {sp['kind']}: sd = CI √n / t(0.975, {n - 1})"
    return 2 * half / 4.0, f"assumed: {sp['kind']} / 4"


def experiments():
    """Every experiment of the thesis with its features: [(id, scenario, kind, [Feature])]."""
    table = measured.metrics_table()
    per = {}
    for (e, q, unit), values in table.items():
        for p, (v, src) in values.items():
            if e == "EC":
                _, sheet, orient = q.split("_")
                key = (f"EC-{sheet}-{orient}", f"EC?sheet={sheet}&orientation={orient}", "EC")
                phase = "peak"
            else:
                key = (f"{e}-IN{p}" if p else e, f"{e}?internode={p}" if p else e, e)
                phase = PHASE[(e, q)]
            sd, note = _sd(e, q, p, v)
            per.setdefault(key, []).append(Feature(q, unit, phase, float(v), float(sd),
                                                   N_SPECIMENS[e], src, note))
    order = ["SC", "LC", "TB", "DC", "CB", "ED", "EC"]
    return sorted(((k[0], k[1], k[2], fs) for k, fs in per.items()), key=lambda r: (order.index(r[2]), r[0]))


def _matches(sel, exp_id, kind):
    """A selection item "SC" (every internode), "SC@4" or an id ("EC-steel-axial")."""
    for s in sel:
        if s == exp_id or s == kind:
            return True
        if "@" in s:
            k, p = s.split("@")
            if k == kind and exp_id == f"{k}-IN{p}":
                return True
    return False


def dataset(fitted=None, held_out=None):
    """The thesis's data: `fitted` / `held_out` select experiments (None: every experiment,
    CB held out as in calibrated-coarse; with `fitted` given and no `held_out`, the others
    are left out)."""
    exps = []
    for exp_id, scen, kind, feats in experiments():
        if fitted is None:
            role = "held_out" if _matches(held_out or DEFAULT_HELD_OUT, exp_id, kind) else "fitted"
        elif _matches(fitted, exp_id, kind):
            role = "fitted"
        elif held_out and _matches(held_out, exp_id, kind):
            role = "held_out"
        else:
            continue
        exps.append(Experiment(exp_id, scen, role, feats))
    return Dataset("thesis", "Kovács 2019, chapter 4, through data/measurements.toml", "data/measurements.toml", exps,
                   str(measured.DATA / "measurements.toml"))
