"""Real runs of the discrepancy workflow: a (scenario, overrides) pair through the MaizeLab
FMU (fmpy, validate.run_one, as the validation runs it) → its features: the validation's
(validate.features) and the curve's phase features (phases.py, on the curve inside the
feature window after the preload). Overrides relative to a scenario value are resolved
against `maizedem-run SCENARIO --list-params` (the lab's own listing), and "dt" against the
FMU's time step. Runs go on Dask (sweep.run) and are cached by key for one FMU build."""

import hashlib
import json
import math
import pathlib
import subprocess
import time

import numpy as np

from .. import fmu, sweep, validate
from . import phases
from .registry import key_of

RUNNER = fmu.REPO / "target" / "release" / "maizedem-run"


def listing(spec, runner=RUNNER):
    """{name: value} of every parameter of scenario `spec` (the lab CLI's --list-params)."""
    r = subprocess.run([str(runner), spec, "--list-params"], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"maizedem-run {spec} --list-params: {r.stderr.strip()}")
    out = {}
    for line in r.stdout.splitlines():
        name, rest = line.split(" = ", 1)
        out[name] = float(rest.split()[0])
    return out


def resolve(spec, ovr, fmu_path, runner=RUNNER):
    """The override text "name=value;…" of [(name, value, times)] (registry.realise)."""
    need_list = any(t not in (None, "dt") for _, _, t in ovr)
    base = listing(spec, runner) if need_list else {}
    dt = None
    if any(t == "dt" for _, _, t in ovr):
        plain = ";".join(f"{n}={v:.9g}" for n, v, t in ovr if t is None)
        dt = fmu.ScenarioInfo(fmu_path, spec, {"overrides": plain} if plain else None).dt
    cur, out = dict(base), {}
    for name, v, t in ovr:
        if t == "factor":
            if name not in base:
                continue
            val = v * base[name]
        elif t == "dt":
            val = v * dt
        elif t:
            if t not in cur:
                raise KeyError(f"{spec}: no parameter '{t}' to scale {name} by")
            val = v * cur[t]
        else:
            val = v
        cur[name] = out[name] = val
    return ";".join(f"{n}={v:.9g}" for n, v in out.items())


def curve_window(spec, run):
    """(s, f) after the preload up to the end of the feature window (validate.feature_end_m),
    or None for experiments without a tool curve (DC, ED, EC)."""
    exp = spec.split("?")[0]
    if exp not in validate.PRELOAD:
        return None
    c = run["curves"]
    s0, m = validate.after_preload(c["tool_displacement"], c["tool_force"], validate.PRELOAD[exp])
    if s0 is None:
        return None
    ss, ff = s0[m], c["tool_force"][m]
    end = validate.feature_end_m(spec)
    if end is not None:
        keep = ss <= end * (1 + 1e-9)
        ss, ff = ss[keep], ff[keep]
    return (ss, ff) if len(ss) >= 10 else None


def run_features(fmu_path, spec, ovr, runner=str(RUNNER)):
    """One real run → {"features": {name: value}, "curve": [[s], [f]] (≤ 201 points),
    "overrides": text, "dt", "seconds"}."""
    t0 = time.time()
    o = resolve(spec, ovr, fmu_path, runner)
    r = validate.run_one(fmu_path, spec, o)
    exp = spec.split("?")[0]
    p = int(spec.split("internode=")[1].split("&")[0]) if "internode=" in spec else 0
    feats = {q: v for (q, _u), v in validate.features(exp, p, r).items()}
    win = curve_window(spec, r)
    curve = None
    if win is not None:
        feats.update(phases.features(*win))
        k = max(1, len(win[0]) // 200)
        curve = [win[0][::k].tolist(), win[1][::k].tolist()]
    feats = {k: (float(v) if v is not None and math.isfinite(v) else None) for k, v in feats.items()}
    return {"features": feats, "curve": curve, "overrides": o, "dt": r["dt"], "seconds": time.time() - t0}


def fmu_tag(path):
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


class Cache:
    """Results by key (registry.key_of), saved after each run, for one FMU build."""

    def __init__(self, path, tag):
        self.path, self.tag = pathlib.Path(path), tag
        saved = json.loads(self.path.read_text()) if self.path.exists() else {}
        if saved and saved.get("fmu_sha256") != tag:
            old = self.path.with_suffix(".other-build.json")
            self.path.rename(old)
            print(f"cache {self.path} was made by another FMU build: moved to {old}", flush=True)
            saved = {}
        self.data = saved.get("runs", {})

    def get(self, key):
        return self.data.get(key)

    def put(self, key, value):
        self.data[key] = value
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps({"fmu_sha256": self.tag, "runs": self.data}))
        tmp.replace(self.path)


ORDER = ("TB", "CB", "DC", "LC", "ED", "SC", "EC")


def run_all(fmu_path, cache, todo, workers, label="runs"):
    """Run every (scenario, overrides) of `todo` not in `cache` on `workers`, longest
    experiments first, with progress; returns the failures [(key, error)]."""
    todo = {key_of(s, o): (s, o) for s, o in todo}
    todo = {k: v for k, v in todo.items() if cache.get(k) is None}
    if not todo:
        return []
    tasks = {k: (str(fmu_path), s, o, str(RUNNER))
             for k, (s, o) in sorted(todo.items(), key=lambda kv: ORDER.index(kv[1][0].split("?")[0]))}
    print(f"{label}: {len(tasks)} runs on {workers.describe()}", flush=True)
    t0, fails = time.time(), []
    for k, (key, res, ex) in enumerate(sweep.run(run_features, tasks, workers), 1):
        spec = todo[key][0]
        if ex is not None:
            fails.append((key, str(ex)))
            print(f"  [{k}/{len(tasks)} {time.time() - t0:6.0f} s] {spec}: FAILED {ex}", flush=True)
            continue
        cache.put(key, res)
        print(f"  [{k}/{len(tasks)} {time.time() - t0:6.0f} s] {spec} ({len(todo[key][1])} overrides): {res['seconds']:.1f} s",
              flush=True)
    return fails


def feature_vector(result, exp):
    """The run's values of experiment `exp`'s dataset features, in order (None if absent)."""
    f = result["features"]
    return [f.get(x.name) for x in exp.features]


__all__ = ["run_features", "run_all", "Cache", "listing", "resolve", "feature_vector", "np"]
