"""The measured data the discrepancy workflow reads (docs/discrepancy.md, "Dataset format").

A dataset is one TOML file: experiments (each a lab scenario without `set`, `resolution`
and `seed`, which the workflow adds), each with its role (`fitted` or `held_out`) and its
measured features (mean, spread = the standard deviation over the specimens, the number of
specimens n, the curve phase it belongs to), and optionally one force–displacement CSV per
specimen, whose phase features (phases.py) are added as features (mean, sd, n over the
specimens). `adapter = "thesis"` reads the features from data/measurements.toml instead
(the thesis's means and printed fits, with the spread the thesis gives, else an assumed
one, each stated), so the thesis's data is one dataset without a copy of its numbers.

    ds = dataset.load("data/discrepancy/thesis-small.toml")
    for e in ds.experiments: e.id, e.scenario, e.role, e.features
"""

import csv
import dataclasses
import math
import pathlib
import tomllib

import numpy as np

from . import phases

SCHEMA = "maizedem.discrepancy.dataset/1"
ROLES = ("fitted", "held_out")
PHASES = ("elastic", "peak", "post_peak", "plateau", "end", "whole")


@dataclasses.dataclass
class Feature:
    name: str
    unit: str
    phase: str
    mean: float
    spread: float  # standard deviation over the specimens
    n: int
    source: str = ""
    spread_source: str = ""

    def z(self, simulated):
        """(simulated − mean) / spread: the residual in specimen standard deviations."""
        return (simulated - self.mean) / self.spread


@dataclasses.dataclass
class Experiment:
    id: str
    scenario: str  # e.g. "SC?internode=4"; the workflow adds set, resolution, seed
    role: str
    features: list
    curves: list = dataclasses.field(default_factory=list)  # paths of per-specimen CSVs

    @property
    def kind(self):
        return self.scenario.split("?")[0]

    @property
    def internode(self):
        q = self.scenario.split("?")[1] if "?" in self.scenario else ""
        opts = dict(kv.split("=") for kv in q.split("&") if kv)
        return int(opts.get("internode", 0))


@dataclasses.dataclass
class Dataset:
    name: str
    description: str
    source: str
    experiments: list
    path: str = ""

    def by_role(self, role):
        return [e for e in self.experiments if e.role == role]

    def feature_rows(self, role=None):
        """[(experiment, feature)] in file order."""
        return [(e, f) for e in self.experiments if role is None or e.role == role for f in e.features]


class DatasetError(ValueError):
    pass


def _check_feature(where, f):
    for k in ("mean", "spread"):
        if not isinstance(f[k], (int, float)) or not math.isfinite(f[k]):
            raise DatasetError(f"{where}: {k} = {f[k]!r} is not a finite number")
    if f["spread"] <= 0:
        raise DatasetError(f"{where}: spread = {f['spread']} must be > 0 (the specimens' standard deviation)")
    if int(f["n"]) < 1:
        raise DatasetError(f"{where}: n = {f['n']} must be ≥ 1")
    if f.get("phase", "whole") not in PHASES:
        raise DatasetError(f"{where}: phase '{f['phase']}' is not one of {', '.join(PHASES)}")


def read_curve(path):
    """A specimen's curve from CSV: columns `displacement_m` and `force_N` (a header row;
    displacement counted from the preload). Returns (s, f) numpy arrays."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows or "displacement_m" not in rows[0] or "force_N" not in rows[0]:
        raise DatasetError(f"{path}: a curve CSV needs the columns displacement_m, force_N")
    s = np.array([float(r["displacement_m"]) for r in rows])
    f = np.array([float(r["force_N"]) for r in rows])
    return s, f


def write_curve(path, s, f):
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["displacement_m", "force_N"])
        for a, b in zip(s, f):
            w.writerow([f"{a:.9g}", f"{b:.9g}"])


def curve_features(curves):
    """Phase features of several specimens' curves: {name: Feature} with their mean, sample
    standard deviation (n − 1; the mean's magnitude × 1e-3 for one specimen, marked) and n;
    a feature only where every specimen's curve has it."""
    per = [phases.features(s, f) for s, f in curves]
    out = {}
    for name in per[0] if per else []:
        vs = [p.get(name) for p in per]
        if any(v is None or not math.isfinite(v) for v in vs):
            continue
        m = float(np.mean(vs))
        sd = float(np.std(vs, ddof=1)) if len(vs) > 1 else 0.0
        note = f"sd of {len(vs)} specimens' curves"
        if not sd > 0:
            sd, note = max(abs(m), 1e-12) * 1e-3, "one specimen (or equal ones): spread = 1e-3 × |mean|, not a measured spread"
        out[name] = Feature(name, phases.UNITS[name], phases.PHASE_OF[name], m, sd, len(vs), "curves", note)
    return out


def load(path):
    """Read a dataset file (or the thesis adapter, for data/measurements.toml itself)."""
    path = pathlib.Path(path)
    if path.name == "measurements.toml":
        from . import thesis
        return thesis.dataset()
    with open(path, "rb") as fh:
        t = tomllib.load(fh)
    if t.get("schema") != SCHEMA:
        raise DatasetError(f"{path}: schema = {t.get('schema')!r}, expected {SCHEMA!r}")
    if t.get("adapter") == "thesis":
        from . import thesis
        sel = t.get("select", {})
        ds = thesis.dataset(sel.get("fitted"), sel.get("held_out"))
        ds.name, ds.path = t.get("name", ds.name), str(path)
        ds.description = t.get("description", ds.description)
        return ds
    exps = []
    ids = set()
    for k, e in enumerate(t.get("experiment", [])):
        where = f"{path}: experiment {k + 1} ({e.get('id', '?')})"
        for key in ("id", "scenario", "role"):
            if key not in e:
                raise DatasetError(f"{where}: no `{key}`")
        if e["id"] in ids:
            raise DatasetError(f"{where}: id used twice")
        ids.add(e["id"])
        if e["role"] not in ROLES:
            raise DatasetError(f"{where}: role '{e['role']}' is not fitted or held_out")
        if any(x in e["scenario"] for x in ("set=", "resolution=", "seed=")):
            raise DatasetError(f"{where}: scenario '{e['scenario']}' names set, resolution or seed: the workflow adds them")
        feats = []
        for j, f in enumerate(e.get("feature", [])):
            _check_feature(f"{where} feature {j + 1} ({f.get('name', '?')})", f)
            feats.append(Feature(f["name"], f.get("unit", ""), f.get("phase", "whole"), float(f["mean"]), float(f["spread"]),
                                 int(f["n"]), f.get("source", ""), f.get("spread_source", "")))
        curves = [str((path.parent / c).resolve()) for c in e.get("curves", [])]
        if curves:
            have = {f.name for f in feats}
            derived = curve_features([read_curve(c) for c in curves])
            feats += [f for n, f in derived.items() if n not in have]
        if not feats:
            raise DatasetError(f"{where}: no features and no curves")
        exps.append(Experiment(e["id"], e["scenario"], e["role"], feats, curves))
    if not exps:
        raise DatasetError(f"{path}: no [[experiment]]")
    return Dataset(t.get("name", path.stem), t.get("description", ""), t.get("source", ""), exps, str(path))


def _fmt(v):
    return repr(float(v)) if isinstance(v, float) else repr(v) if not isinstance(v, str) else '"' + v.replace('"', '\\"') + '"'


def save(ds, path, curves_written=True):
    """Write `ds` as a dataset file (features written out, curves referenced relative to the
    file). The reader gives back the same dataset (tests/python/test_discrepancy.py)."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [f'schema = "{SCHEMA}"', f"name = {_fmt(ds.name)}", f"description = {_fmt(ds.description)}",
             f"source = {_fmt(ds.source)}", ""]
    for e in ds.experiments:
        lines += ["[[experiment]]", f"id = {_fmt(e.id)}", f"scenario = {_fmt(e.scenario)}", f"role = {_fmt(e.role)}"]
        if e.curves:
            rel = [str(pathlib.Path(c).resolve().relative_to(path.parent.resolve())) for c in e.curves]
            lines.append("curves = [" + ", ".join(_fmt(r) for r in rel) + "]")
        derived = set(phases.UNITS) if e.curves else set()
        for f in e.features:
            if f.name in derived:
                continue  # the reader derives these from the curves again
            lines += ["[[experiment.feature]]", f"name = {_fmt(f.name)}", f"unit = {_fmt(f.unit)}", f"phase = {_fmt(f.phase)}",
                      f"mean = {f.mean!r}", f"spread = {f.spread!r}", f"n = {f.n}", f"source = {_fmt(f.source)}",
                      f"spread_source = {_fmt(f.spread_source)}"]
        lines.append("")
    path.write_text("\n".join(lines))
    return path
