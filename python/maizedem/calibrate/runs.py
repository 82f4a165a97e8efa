"""The runs of a calibration and their features: group factors → parameter overrides
(`entries`), the scenarios of a fitted point, the cache of run features (one FMU build), the
pool that runs what is not cached, and the sensitivities from perturbed runs."""

import json
import math
import time

from .. import measured, sweep, validate
from .config import DC_INTERNODES, EXPERIMENTS, PERTURBATION, REF, SENSITIVITY_INTERNODE, bond_ref, groups


def entries(state, p, factors, yield_strain=None, hardening=None):
    """Override entries {name: value} of internode p for group factors {group: k}, and the
    yield stress of its skin_longitudinal bonds at `yield_strain` (default:
    state.yield_strain[p]; 0 = elastic) with plastic modulus `hardening` x E_B (default:
    state.skin_hardening[p], else 0)."""
    out = {}

    def bond(cls, fields, k):
        # groups compose by multiplication (skin_longitudinal and its _stiffness share E_B)
        for f in fields:
            v = bond_ref(cls)[f]
            if isinstance(v, (int, float)):
                name = f"bond_class.{cls}.IN-{p}.{f}"
                out[name] = k * out.get(name, v)

    def core_ep(k):
        # `core` and `core_particles` compose on the core particles' E_P
        name = f"material.core.IN-{p}.youngs_modulus"
        out[name] = k * out.get(name, REF["material"]["stalk_core"]["youngs_modulus"])

    for g, k in factors.items():
        if g in ("skin_transversal", "skin_longitudinal"):
            bond(g, ("youngs_modulus", "tensile_strength", "shear_strength"), k)
        elif g == "skin_longitudinal_stiffness":
            # E_B alone: moves the failure strain, so the displacement of the TB peak (Eq. 4.20)
            bond("skin_longitudinal", ("youngs_modulus",), k)
        elif g == "core":
            for cls in ("core", "skin_core"):
                bond(cls, ("youngs_modulus", "tensile_strength"), k)
            core_ep(k)
        elif g == "core_particles":
            core_ep(k)
        elif g == "skin_particles":
            out[f"material.skin.IN-{p}.youngs_modulus"] = k * REF["material"]["stalk_skin"]["youngs_modulus"]
        elif g == "skin_geometry_contact":
            out[f"interaction.skin.IN-{p}.steel.modulus_scale"] = k
        else:
            raise ValueError(g)
    eps = state.yield_strain.get(p) if yield_strain is None else yield_strain
    h = state.skin_hardening.get(p, 0.0) if hardening is None else hardening
    if eps:  # the elastic–plastic skin: σ_y = ε_y E_B, H = h E_B of this internode's longitudinal bonds
        e_b = out.get(f"bond_class.skin_longitudinal.IN-{p}.youngs_modulus", bond_ref("skin_longitudinal")["youngs_modulus"])
        out[f"bond_class.skin_longitudinal.IN-{p}.yield_stress"] = eps * e_b
        if h:
            out[f"bond_class.skin_longitudinal.IN-{p}.hardening_modulus"] = h * e_b
    return out


def override_text(d):
    return ";".join(f"{k}={v:.9g}" for k, v in sorted(d.items()))


def spec(cfg, e, p, resolution, seed=0):
    return (f"{e}?internode={p}&set=reference&resolution={resolution}" + ("&pith=1" if cfg.pith else "")
            + (f"&seed={seed}" if seed else ""))


class Cache:
    """Features of every run, by (scenario, overrides); saved after each run. Tied to one
    FMU build (`tag` = SHA-256 of the .fmu): a scenario name means another run once the
    engine or an experiment's defaults change, so a cache of another build is set aside."""

    def __init__(self, path, tag):
        self.path, self.tag = path, tag
        saved = json.loads(path.read_text()) if path.exists() else {}
        if saved and saved.get("fmu_sha256") != tag:
            old = path.with_suffix(".other-build.json")
            path.rename(old)
            print(f"cache {path} was made by another FMU build: moved to {old}, starting afresh", flush=True)
            saved = {}
        self.data = saved.get("runs", {})

    def key(self, s, o):
        return f"{s}|{o}"

    def get(self, s, o):
        return self.data.get(self.key(s, o))

    def put(self, s, o, value):
        self.data[self.key(s, o)] = value
        self.path.write_text(json.dumps({"fmu_sha256": self.tag, "runs": self.data}, indent=0))


def run_features(fmu_path, s, o):
    """One FMU run → {"features": {"quantity[unit]": value}, "seconds": t} (the features of
    the validation report)."""
    e = experiment_of(s)
    p = int(s.split("internode=")[1].split("&")[0]) if "internode=" in s else 0
    try:
        r = validate.run_one(fmu_path, s, o)
    except Exception as ex:  # fmpy's exceptions do not pickle back to the pool: pass the text
        raise RuntimeError(f"{s} with overrides '{o}': {ex}") from None
    feats = {f"{q}[{u}]": v for (q, u), v in validate.features(e, p, r).items()}
    return {"features": feats, "seconds": r["seconds"]}


def run_all(fmu_path, workers, cache, todo):
    """Run [(scenario, overrides)] not yet cached on `workers` (a sweep.Workers), with
    progress; the first failure stops the calibration (after the runs already started)."""
    todo = [(s, o) for s, o in todo if cache.get(s, o) is None]
    if not todo:
        return
    t0 = time.time()
    first_error = None
    for k, ((s, o), res, ex) in enumerate(sweep.run(run_features, {(s, o): (str(fmu_path), s, o) for s, o in todo}, workers), 1):
        if ex is not None:
            first_error = first_error or ex
            print(f"  [{k}/{len(todo)}] {s}: FAILED {ex}", flush=True)
            continue
        cache.put(s, o, res)
        print(f"  [{k}/{len(todo)} {time.time() - t0:6.0f} s] {s} {'(overrides)' if o else ''}: {res['seconds']:.1f} s", flush=True)
    if first_error is not None:
        raise first_error


def experiment_of(s):
    return s.split("?")[0]


def values(cache, s, o):
    """{(experiment, quantity, unit): simulated} of a cached run (every feature)."""
    e = experiment_of(s)
    out = {}
    for name, v in cache.get(s, o)["features"].items():
        q, u = name[:-1].split("[")
        out[(e, q, u)] = v
    return out


def point_runs(cfg, state, p, factors, resolution, dc_everywhere=False, yield_strain=None, hardening=None, seeds=None):
    """The runs of one fitted point: SC, LC, TB; DC where it is measured (or always); each at
    every seed of `seeds` (default cfg.seeds)."""
    o = override_text(entries(state, p, factors, yield_strain, hardening))
    exps = [e for e in EXPERIMENTS if e != "DC" or dc_everywhere or p in DC_INTERNODES]
    return [(spec(cfg, e, p, resolution, k), o) for k in (cfg.seeds if seeds is None else seeds) for e in exps]


def collect(cache, runs):
    """{(experiment, quantity, unit): simulated} of cached runs; a feature of runs at several
    seeds is their mean, NaN unless every seed's run has it (a run that ended early must not
    pass for a mean of the others)."""
    per_key, n_runs = {}, {}
    for s, o in runs:
        e = experiment_of(s)
        n_runs[e] = n_runs.get(e, 0) + 1
        for key, v in values(cache, s, o).items():
            per_key.setdefault(key, []).append(v)
    out = {}
    for key, vs in per_key.items():
        ok = len(vs) == n_runs[key[0]] and all(math.isfinite(v) for v in vs)
        out[key] = sum(vs) / len(vs) if ok else float("nan")
    return out


def measured_point(p, sim):
    """{key: (simulated, measured)} for the features of internode p that were measured."""
    table = measured.metrics_table()
    out = {}
    for key, v in sim.items():
        m = table.get(key, {}).get(p)
        if m is not None and v is not None and math.isfinite(v):
            out[key] = (v, m[0])
    return out


def perturbed(center, g):
    """The factors `center` ({group: k}) with group g's factor times PERTURBATION."""
    return dict(center, **{g: center.get(g, 1.0) * PERTURBATION})


def sensitivity_runs(cfg, state, centers, resolution):
    """The runs behind the sensitivities: at each section's internode, its centre point
    (`centers[section]`, {group: k}; {} = the reference set) and one run per group."""
    return [r for sec, c in centers.items() for f in [c] + [perturbed(c, g) for g in groups(cfg, sec)]
            for r in point_runs(cfg, state, SENSITIVITY_INTERNODE[sec], f, resolution, True, seeds=cfg.seeds[:1])]


def sensitivities(cfg, state, cache, resolution, centers):
    """{section: {(e, q, u): {group: S}}} from the perturbed runs at the section's internode."""
    sens = {}
    for sec in centers:
        p = SENSITIVITY_INTERNODE[sec]
        base = collect(cache, point_runs(cfg, state, p, centers[sec], resolution, True, seeds=cfg.seeds[:1]))
        sens[sec] = {}
        for g in groups(cfg, sec):
            pert = collect(cache, point_runs(cfg, state, p, perturbed(centers[sec], g), resolution, True, seeds=cfg.seeds[:1]))
            for key, v0 in base.items():
                v1 = pert.get(key, float("nan"))
                if v0 > 0 and v1 > 0:
                    sens[sec].setdefault(key, {})[g] = math.log(v1 / v0) / math.log(PERTURBATION)
    return sens


def homogeneity(row):
    """Σ_j S_j over the groups that scale whole classes (without the E_B-only group, which
    would count E_B twice): 1 for a force or work if the groups were every modulus and
    strength (degree one), 0 for a displacement (TB DoP). The skin-geometry pair factor is left
    out too: skin_particles already scales that pair's E*; and core_particles, whose E_P core already counts."""
    return sum(v for g, v in row.items() if g not in ("skin_longitudinal_stiffness", "skin_geometry_contact", "core_particles"))
