"""Effect signatures: finite-difference sensitivities of every dataset feature to each base
factor and each candidate effect (its jump when switched on at its nominal parameters, and
the slope in each of its parameters), from real runs at one seed (common random numbers:
the base and every perturbed run share the seed, so the differences are not seed noise).

The linear surrogate of candidate c at θ = (ln k_g for the base factors, θ_j for c's
parameters; θ = ln value for a log-scale parameter):

    y_i(θ) = y0_i + Σ_g J_ig ln k_g + [c applies to i] (Δ_ic + Σ_j P_icj (θ_j − θ_j,nominal))

It is built once per (dataset experiments, set, resolution, base-off list, seed) and stored
with its provenance (signatures.json: every run's scenario, overrides and seconds, the FMU's
SHA-256, the command)."""

import json
import math

from .registry import Point, key_of, realise

FACTOR_STEP = 1.25  # k of a base-factor run (ln 1.25 = 0.22)


def plan(ds, reg, set_name, resolution, base_off=(), seed=0, candidates=None):
    """{(experiment id, label): (scenario, overrides)}; labels ("base",), ("factor", g),
    ("on", c), ("param", c, name). Runs identical to the base (an effect that does not
    apply) are not planned."""
    out = {}
    cands = [e for e in reg.effects if e.name != "none" and (candidates is None or e.name in candidates)]
    p0 = Point(seed=seed)
    for exp in ds.experiments:
        rel = lambda pt: realise(reg, pt, exp, set_name, resolution, base_off)  # noqa: E731
        out[(exp.id, ("base",))] = rel(p0)
        for f in reg.base_factors:
            r = rel(p0.with_(factors=((f.name, FACTOR_STEP),)))
            if r != out[(exp.id, ("base",))]:
                out[(exp.id, ("factor", f.name))] = r
        for c in cands:
            if not c.applies(exp.kind, exp.internode):
                continue
            nominal = tuple((p.name, p.nominal) for p in c.parameters)
            out[(exp.id, ("on", c.name))] = rel(p0.with_(effect=c.name, params=nominal))
            for p in c.parameters:
                moved = tuple((q.name, q.from_theta(q.to_theta(q.nominal) + (p.step() if q is p else 0.0))) for q in c.parameters)
                out[(exp.id, ("param", c.name, p.name))] = rel(p0.with_(effect=c.name, params=moved))
    return out


def build(ds, reg, plan_, cache):
    """The surrogate's arrays from cached runs: {exp id: {"y0": [..], "J": {g: [..]},
    "delta": {c: [..]}, "P": {c: {name: [..]}}}}, a None entry where a run lacks a value."""
    sig = {}
    for exp in ds.experiments:
        def vec(label):
            key = plan_.get((exp.id, label))
            if key is None:
                return None
            res = cache.get(key_of(*key))
            if res is None:
                raise KeyError(f"{exp.id} {label}: not run yet")
            return [res["features"].get(f.name) for f in exp.features]

        y0 = vec(("base",))
        d = {"y0": y0, "J": {}, "delta": {}, "P": {}}
        sub = lambda a, b, h: [(x - y) / h if x is not None and y is not None else None for x, y in zip(a, b)]  # noqa: E731
        for f in reg.base_factors:
            v = vec(("factor", f.name))
            d["J"][f.name] = sub(v, y0, math.log(FACTOR_STEP)) if v is not None else [0.0] * len(y0)
        for c in reg.effects:
            on = vec(("on", c.name)) if c.name != "none" else None
            if on is None:
                continue
            d["delta"][c.name] = sub(on, y0, 1.0)
            d["P"][c.name] = {}
            for p in c.parameters:
                v = vec(("param", c.name, p.name))
                d["P"][c.name][p.name] = sub(v, on, p.step())
        sig[exp.id] = d
    return sig


def save(path, sig, plan_, cache, provenance):
    runs = [{"experiment": eid, "label": list(label), "scenario": s, "overrides": (cache.get(key_of(s, o)) or {}).get("overrides"),
             "seconds": (cache.get(key_of(s, o)) or {}).get("seconds")} for (eid, label), (s, o) in plan_.items()]
    path.write_text(json.dumps({"provenance": provenance, "runs": runs, "signatures": sig}, indent=1))
