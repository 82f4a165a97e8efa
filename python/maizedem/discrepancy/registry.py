"""The candidate effects and the base factors (data/discrepancy/effects.toml), and how a
model point (an effect with its parameter values, the base factors, a seed) becomes a lab
scenario name and an override list for one experiment. The physics of every effect is a
switch of the Rust model; this module only writes names and numbers."""

import dataclasses
import math
import pathlib
import tomllib

from .. import measured

REGISTRY = measured.DATA / "discrepancy" / "effects.toml"
SCHEMA = "maizedem.discrepancy.effects/1"


@dataclasses.dataclass(frozen=True)
class Parameter:
    name: str
    unit: str
    override: tuple
    times: str | None
    prior: tuple
    nominal: float
    scale: str  # "log" or "linear"
    source: str = ""

    def to_theta(self, v):
        return math.log(v) if self.scale == "log" else v

    def from_theta(self, t):
        return math.exp(t) if self.scale == "log" else t

    @property
    def theta_bounds(self):
        return tuple(self.to_theta(v) for v in self.prior)

    def step(self):
        """The finite-difference step in theta: a quarter of the prior range."""
        lo, hi = self.theta_bounds
        return 0.25 * (hi - lo)


@dataclasses.dataclass(frozen=True)
class Effect:
    name: str
    description: str
    switch: str
    experiments: tuple
    internodes: tuple | None
    on_options: str
    off_options: str
    on_overrides: tuple  # ((name, value), ...)
    off_overrides: tuple
    parameters: tuple
    source: str = ""

    def applies(self, kind, p):
        return self.name != "none" and kind in self.experiments and (self.internodes is None or p in self.internodes)

    @property
    def n_params(self):
        return len(self.parameters)


@dataclasses.dataclass(frozen=True)
class BaseFactor:
    name: str
    description: str
    scales: tuple
    prior: tuple
    source: str = ""

    @property
    def theta_bounds(self):
        return (math.log(self.prior[0]), math.log(self.prior[1]))


@dataclasses.dataclass(frozen=True)
class Registry:
    effects: tuple
    base_factors: tuple
    path: str

    def effect(self, name):
        for e in self.effects:
            if e.name == name:
                return e
        raise KeyError(f"no effect '{name}' in {self.path} (have: {', '.join(e.name for e in self.effects)})")

    def factor(self, name):
        for f in self.base_factors:
            if f.name == name:
                return f
        raise KeyError(f"no base factor '{name}' in {self.path}")


def load(path=REGISTRY):
    with open(path, "rb") as fh:
        t = tomllib.load(fh)
    if t.get("schema") != SCHEMA:
        raise ValueError(f"{path}: schema {t.get('schema')!r}, expected {SCHEMA!r}")
    effects = []
    for e in t["effect"]:
        params = tuple(Parameter(p["name"], p.get("unit", ""), tuple(p["override"]), p.get("times"), tuple(p["prior"]),
                                 float(p["nominal"]), p.get("scale", "linear"), p.get("source", ""))
                       for p in e.get("parameter", []))
        if len(params) > 2:
            raise ValueError(f"{path}: effect {e['name']}: at most 2 parameters")
        for p in params:
            if not (p.prior[0] <= p.nominal <= p.prior[1]) or (p.scale == "log" and p.prior[0] <= 0):
                raise ValueError(f"{path}: effect {e['name']} parameter {p.name}: nominal {p.nominal} outside prior {p.prior}")
        effects.append(Effect(e["name"], e.get("description", "").strip(), e.get("switch", ""), tuple(e.get("experiments", [])),
                              tuple(e["internodes"]) if "internodes" in e else None, e.get("on_options", ""),
                              e.get("off_options", ""), tuple(e.get("on_overrides", {}).items()),
                              tuple(e.get("off_overrides", {}).items()), params, e.get("source", "")))
    if not any(e.name == "none" for e in effects):
        raise ValueError(f"{path}: no effect 'none' (the base model)")
    factors = tuple(BaseFactor(f["name"], f.get("description", ""), tuple(f["scales"]), tuple(f["prior"]), f.get("source", ""))
                    for f in t.get("base_factor", []))
    return Registry(tuple(effects), factors, str(path))


@dataclasses.dataclass(frozen=True)
class Point:
    """A model: `effect` on with `params` {name: value}, base `factors` {name: k}, at `seed`."""

    effect: str = "none"
    params: tuple = ()  # ((name, value), ...)
    factors: tuple = ()  # ((name, k), ...)
    seed: int = 0

    def with_(self, **kw):
        return dataclasses.replace(self, **kw)


def realise(reg, point, exp, set_name, resolution, base_off=()):
    """(scenario, overrides) of experiment `exp` (dataset.Experiment) at `point`: overrides
    as [(name, value, times)] with `times` None (the value itself), "factor" (value × the
    scenario's own value of name; skipped where the scenario has no such name), a parameter
    name whose value (after the factors) multiplies `value`, or "dt" (resolved on the worker:
    runs.resolve). The factors come first, so an effect's value relative to a factored
    parameter follows the factor. The effect is on only where it applies (else the run is
    the base's)."""
    kind, p = exp.kind, exp.internode
    sub = lambda s: s.replace("{p}", str(p))  # noqa: E731
    eff = reg.effect(point.effect)
    on = eff.applies(kind, p)
    opts, ovr = [], []
    for name in base_off:
        off = reg.effect(name)
        if off.applies(kind, p) and not (on and off.name == eff.name):
            if off.off_options:
                opts.append(off.off_options)
            ovr += [(sub(k), float(v), None) for k, v in off.off_overrides]
    for fname, k in point.factors:
        if k != 1.0:  # factor × the scenario's value: `runs.resolve` skips names the scenario lacks
            ovr += [(sub(s), k, "factor") for s in reg.factor(fname).scales]
    if on:
        if eff.on_options:
            opts.append(eff.on_options)
        ovr += [(sub(k), float(v), None) for k, v in eff.on_overrides]
        for prm in eff.parameters:
            v = dict(point.params).get(prm.name, prm.nominal)
            t = prm.times
            ovr += [(sub(o), v, sub(o) if t == "self" else sub(t) if t and t != "dt" else t) for o in prm.override]
    scen = exp.scenario + ("&" if "?" in exp.scenario else "?") + f"set={set_name}"
    if kind != "EC":
        scen += f"&resolution={resolution}"
    if point.seed:
        scen += f"&seed={point.seed}"
    for o in opts:
        scen += "&" + o
    return scen, tuple(ovr)


def key_of(scen, ovr):
    return scen + "|" + ";".join(f"{n}={v!r}" + (f"*{t}" if t else "") for n, v, t in ovr)
