"""Calibration of the default (coarse) resolution against the thesis's measurements, with
scipy, through the MaizeLab FMU (fmpy). Writes data/parameters/calibrated-coarse.toml.

    python -m maizedem.calibrate [--iterations 2] [--jobs 2] [--start SET.toml] [--pith]
                                 [--internodes 6,7,8,9,10] [--neighbour-starts | --tool-contact-at-reference]
                                 [--start-at P:GROUP=K,...] [--loss linear|soft_l1|huber|cauchy]
    python -m maizedem.calibrate --start SET.toml [--skin-yield-strains 0.045,0.022] [--try P:GROUP=K,...[,skin_yield_strain=E][,skin_hardening=H]]
                                 [--internodes ...]
    python -m maizedem.calibrate --ec-only [--ear-body-restitution]
    python -m maizedem.calibrate --ed-only

Why a calibration: the reference set (Tables 5.4, 5.5) was calibrated by the thesis for its
own particles (IN-4 skin d_p 1.4 mm). The coarse skin ring is thicker (20 spheres, 2.5 mm at
IN-4), so its ring bending stiffness (∝ E t³) and its crushed-layer thickness differ and the
reference set gives 3–10× the measured forces at the default resolution.

What is fitted, per internode p: factors k on the reference values (E_B and the strengths of
a bond class scaled together, so the failure strain of the thesis stays, except where said):
  skin_transversal  — E_B, S_T, S_S of the P41–P42 bonds (ring bending: SC, LC)
  skin_longitudinal — E_B, S_T, S_S of the P41–P41/P42–P42 bonds (TB)
  skin_longitudinal_stiffness — E_B alone of those bonds (moves their failure strain: TB
                      peak vs its displacement and the work)
  core              — E_B, S_T of core and skin–core bonds, E_P of core particles (Section A;
                      Section B too with the pith)
  core_particles    — E_P of the core (pith) particles alone, on top of `core` (the same
                      sections): the Hertz contacts of the compacted core, which carry the
                      end of SC (κ → 0.75) once the core bonds have broken (6.2, Table 6.1),
                      apart from the core bonds that carry LC, TB and the start of SC
  skin_particles    — E_P of the skin particles (Hertz contacts of the crushed skin)
  skin_geometry_contact — Section A: E*, G* of the skin particles' contacts with the steel
                      tools, plates and supports, times k (`modulus_scale` of that pair; k = 1:
                      from the skin E_P). Tool indentation vs crushed-skin compaction: a soft
                      E_P keeps the SC end force down but puts mm of contact compliance under
                      the TB tool (docs/calibration.md); bounds 0.5 <= k <= 400
and, plant-wide, the ear–sheet restitution per sheet (EC) and the shank–ear tensile strength
(ED, at the shank E_B of 7.2; `--ed-only` refits it alone). Metrics: SC F(κ = 0.75) and work,
LC F_max, F_constant and work, TB F_max, F_ultimate, DoP (Eq. 4.20) and work, DC work.

`--start SET.toml` starts from a fitted set (its factors are the first point, the
sensitivities are taken there, its EC and ED results are kept) instead of the reference
set; the commands that made the start set are stored as `previous_commands`.
`--internodes` fits only those internodes (needs `--start`; the others' tables are copied
from the start set verbatim). `--neighbour-starts` (with `--start`) first runs each fitted internode also at its
same-section neighbours' factors and starts from the best of these points (`best_point`: most
metrics, then most within 30 %, within 15 %, then least squared log error), which is then its
`factors_start`. `--tool-contact-at-reference` (with `--start`) starts the fitted Section A
internodes with skin_geometry_contact = 1 / skin_particles (the skin–tool contacts at Table
5.4's E_P) and keeps the start set's own point as a candidate for the stored one (labelled
start_set; if it wins, the internode's tables are copied verbatim). `--start-at P:GROUP=K,...`
(with `--start`, repeatable) starts internode P's fit with those group factors, its other groups
from the start set, again with the start set's point as a candidate. Whenever an internode is
stored at the start set's own factors, its tables are copied verbatim. `--pith` models the Section B pith (data/plant.toml [structure.section_B_pith];
not the thesis's model): every run gets `pith=1`, Section B fits the core group too (starting
from the geometric mean of the start set's Section A core factors where the start set has no
Section B core), and the set says `[model] section_b_pith = true`. A start set with the pith
implies `--pith`.

`--skin-yield-strains E1,E2,...` (with `--start`; instead of steps 2-4 below) adds the plastic
hinge the thesis names as missing (7.3: the V-shaped collapse zone of TB and CB): each fitted
internode is run at its start factors with its skin_longitudinal bonds elastic–plastic
(bond/plasticity.rs, no hardening) at each yield strain ε_y (σ_y = ε_y E_B), and stores the
best (`best_point`) of these points and its start point. The set writes `plastic = {...}` in
the internode's skin_longitudinal table and `skin_yield_strain` in `[fit.IN-p]`; a later
`--start` fit keeps each internode's yield strain and fits the factors around it.
`--try P:GROUP=K,...[,skin_yield_strain=E][,skin_hardening=H]` (with `--start`, repeatable) adds
one more such candidate for internode P: its start point with those factors (and yield strain,
and the hinge's plastic modulus H x E_B: H < 0 softens, written as `skin_hardening`) changed,
e.g. a probed point the linearised fit does not reach; with either option there is no fit
step, and each tried text is written as `tried` in `[fit.IN-p]`.

How (a chord / fixed-Jacobian Gauss–Newton on logarithms):
 1. baseline: SC, LC, TB (every internode) and DC (IN-1, IN-10, the measured ones) with the
    reference set (or the `--start` set);
 2. sensitivities d ln(metric) / d ln(k) from one run per group with k halved, on IN-4 for
    Section A and IN-8 for Section B (the homogeneity check Σ_j S_j ≈ 1 is printed: scaling
    every modulus and strength together scales every force and work);
 3. per internode, scipy.optimize.least_squares on r = ln(model) − ln(measured) with the
    log-linear model, bounds 0.02 ≤ k ≤ 5 and a weak pull (0.05) towards the reference;
    `--loss` picks scipy's loss (default linear; the robust ones turn at a 15 % residual, so
    a metric out of the model's reach stops pulling the others);
 4. the fitted factors are run for real (the same experiments); the realised residuals are
    the ones stored; the next iteration linearises around the realised point, with the
    sensitivities of each internode updated by Broyden's rank-one secant rule from its
    realised steps, and moves each ln k by at most 2 (trust region).
EC: scipy.optimize.least_squares over the restitution of each sheet with real runs (both
orientations share one value per sheet, so one residual of the two can stay). `--ec-only`
refits just these two values and rewrites their tables of the set in place (each table keeps
its residuals and the command); a later `--start` fit carries them over.
`--ear-body-restitution` fits EC and ED with the ear's restitution as one body (the ear's
spheres engage one after another when it lands on its side, and E.6, set for one Hertz
contact, damps that curve more: CR radial < axial at one e; ours, not the thesis's model)
and writes `[model] ear_body_restitution = true`; a start set with it, or the rewritten set
of `--ec-only` / `--ed-only`, implies it.

Every run is cached in out/calibration/runs.json (by scenario and overrides, for one FMU
build), so an interrupted calibration resumes. Nothing physical is computed here: every number comes from
an FMU run; this file only fits factors.
"""

import argparse
import concurrent.futures as cf
import datetime
import hashlib
import json
import math
import pathlib
import sys
import time
import tomllib

import numpy as np
from scipy.optimize import least_squares, root_scalar

from . import fmu, measured, validate

REF = measured.load("parameters/reference.toml")
SECTION_A = range(1, 6)
SENSITIVITY_INTERNODE = {"A": 4, "B": 8}
GROUPS = {"A": ["skin_transversal", "skin_longitudinal", "skin_longitudinal_stiffness", "core", "skin_particles",
                "skin_geometry_contact", "core_particles"],
          "B": ["skin_transversal", "skin_longitudinal", "skin_longitudinal_stiffness", "skin_particles"]}
PITH = False  # the Section B pith is modelled (--pith); set once by main()
EAR_BODY = False  # the ear's restitution is one body's (--ear-body-restitution); set once by main()
EXPERIMENTS = ("SC", "LC", "TB", "DC")
# The seeds every realised point runs at (`--seeds`): its features are their mean, the model
# figure comparable with a measured mean over 10 stalks (docs/calibration.md, "The score at
# other seeds"). The sensitivities run at the first seed only: each is a ratio of two runs at
# one seed. Set once by main().
SEEDS = (0,)
DC_INTERNODES = (1, 10)  # the only measured DC works (4.2.5)
PERTURBATION = 0.5
BOUNDS = (math.log(0.02), math.log(5.0))
# Per-group bounds (the others: BOUNDS). A stiffer tool contact is the point of
# skin_geometry_contact; up to 400 so that it can hold the tool contact at Table 5.4's E_P
# (k = 1 / skin_particles) for a skin E_P down to its bound. skin_particles may go to 0.005
# once the tool contact has its own factor: the skin–skin and skin–core contacts then only
# stand in for the compaction of the overfilled SC gap (docs/calibration.md).
GROUP_BOUNDS = {"skin_geometry_contact": (math.log(0.5), math.log(400.0)),
                "skin_particles": (math.log(0.005), math.log(5.0))}
PULL = 0.05
# The skin's plastic hinge (`--skin-yield-strains`; ours, 7.3 names it as missing): internode
# p → yield strain ε_y of its skin_longitudinal bonds (elastic–plastic law, no hardening);
# σ_y = ε_y E_B. Absent = elastic (Table 5.4). Set once by main() (from the start set, and
# by the candidate step).
YIELD_STRAIN = {}
# The hinge's plastic modulus as a fraction of E_B (`--try P:...,skin_hardening=h`): p → h,
# H = h E_B, h < 0 softens (the hinge loses strength with plastic flow, down to zero: the
# collapsed V-zone of a brittle upper internode, whose TB force falls after its first peak);
# absent = 0, perfectly plastic. Only with a yield strain. Set once by main(), as YIELD_STRAIN.
SKIN_HARDENING = {}
# The least-squares loss of the fit step (`--loss`): "linear" (plain least squares, the fits up
# to fit 8) or a robust one of scipy.optimize.least_squares, which turns from quadratic to
# slower growth at LOSS_SCALE = ln 1.15, the report's 15 % band: a metric the coarse model cannot
# reach (SC F +110 % at IN-10, TB DoP +550 % at IN-9) then stops dragging the factors that
# could bring the rest within 15 %. The pull towards the reference goes through the same
# loss, so it weakens beyond |ln k| ≈ 2.8. Set once by main().
LOSS = "linear"
LOSSES = ("linear", "soft_l1", "huber", "cauchy")
LOSS_SCALE = math.log(1.15)
SET_NAME = "calibrated-coarse"
OUT_TOML = measured.DATA / "parameters" / f"{SET_NAME}.toml"


def section(p):
    return "A" if p in SECTION_A else "B"


def groups(sec):
    """The fitted groups of a section: GROUPS, and the core (core, core_particles) in Section B with the pith."""
    return GROUPS[sec] + (["core", "core_particles"] if PITH and sec == "B" else [])


def bond_ref(cls):
    return REF["bond_class"][cls]


def entries(p, factors, yield_strain=None, hardening=None):
    """Override entries {name: value} of internode p for group factors {group: k}, and the
    yield stress of its skin_longitudinal bonds at `yield_strain` (default: YIELD_STRAIN[p];
    0 = elastic) with plastic modulus `hardening` x E_B (default: SKIN_HARDENING[p], else 0)."""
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
    eps = YIELD_STRAIN.get(p) if yield_strain is None else yield_strain
    h = SKIN_HARDENING.get(p, 0.0) if hardening is None else hardening
    if eps:  # the elastic–plastic skin: σ_y = ε_y E_B, H = h E_B of this internode's longitudinal bonds
        e_b = out.get(f"bond_class.skin_longitudinal.IN-{p}.youngs_modulus", bond_ref("skin_longitudinal")["youngs_modulus"])
        out[f"bond_class.skin_longitudinal.IN-{p}.yield_stress"] = eps * e_b
        if h:
            out[f"bond_class.skin_longitudinal.IN-{p}.hardening_modulus"] = h * e_b
    return out


def override_text(d):
    return ";".join(f"{k}={v:.9g}" for k, v in sorted(d.items()))


def spec(e, p, resolution, seed=0):
    return (f"{e}?internode={p}&set=reference&resolution={resolution}" + ("&pith=1" if PITH else "")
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


def run_all(fmu_path, jobs, cache, todo):
    """Run [(scenario, overrides)] not yet cached, `jobs` at a time, with progress."""
    todo = [(s, o) for s, o in todo if cache.get(s, o) is None]
    if not todo:
        return
    t0 = time.time()
    with cf.ProcessPoolExecutor(max_workers=jobs) as pool:
        futs = {pool.submit(run_features, str(fmu_path), s, o): (s, o) for s, o in todo}
        for k, fut in enumerate(cf.as_completed(futs), 1):
            s, o = futs[fut]
            res = fut.result()
            cache.put(s, o, res)
            print(f"  [{k}/{len(todo)} {time.time() - t0:6.0f} s] {s} {'(overrides)' if o else ''}: {res['seconds']:.1f} s", flush=True)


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


def point_runs(p, factors, resolution, dc_everywhere=False, yield_strain=None, hardening=None, seeds=None):
    """The runs of one fitted point: SC, LC, TB; DC where it is measured (or always); each at
    every seed of `seeds` (default SEEDS)."""
    o = override_text(entries(p, factors, yield_strain, hardening))
    exps = [e for e in EXPERIMENTS if e != "DC" or dc_everywhere or p in DC_INTERNODES]
    return [(spec(e, p, resolution, k), o) for k in (SEEDS if seeds is None else seeds) for e in exps]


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


def sensitivity_runs(centers, resolution):
    """The runs behind the sensitivities: at each section's internode, its centre point
    (`centers[section]`, {group: k}; {} = the reference set) and one run per group."""
    return [r for sec, c in centers.items() for f in [c] + [perturbed(c, g) for g in groups(sec)]
            for r in point_runs(SENSITIVITY_INTERNODE[sec], f, resolution, True, seeds=SEEDS[:1])]


def sensitivities(cache, resolution, centers):
    """{section: {(e, q, u): {group: S}}} from the perturbed runs at the section's internode."""
    sens = {}
    for sec in centers:
        p = SENSITIVITY_INTERNODE[sec]
        base = collect(cache, point_runs(p, centers[sec], resolution, True, seeds=SEEDS[:1]))
        sens[sec] = {}
        for g in groups(sec):
            pert = collect(cache, point_runs(p, perturbed(centers[sec], g), resolution, True, seeds=SEEDS[:1]))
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


def cost(point):
    return sum(math.log(s / m) ** 2 for s, m in point.values() if s > 0 and m > 0)


START_FROM = {}  # internode → which factors its fit started from, when --neighbour-starts chose
TRIED = {}  # internode → {try_<n>: the --try text}, written into its fit table


def neighbour_starts(p, x_start):
    """[(q, x_q)]: the start factors of p's neighbours in the same section (`--neighbour-starts`;
    their groups are p's). A fit that ends in a poor local point is often next to a
    neighbour's good one: the measured features vary smoothly along the stalk."""
    return [(q, x_start[q]) for q in (p - 1, p + 1) if q in x_start and section(q) == section(p) and x_start[q] != x_start[p]]


def within(point, tol):
    """How many of a point's metrics are within `tol` (relative) of the measurement."""
    return sum(abs(s / m - 1) <= tol for s, m in point[1].values())


def point_score(point):
    """'n15/n30 of n' of a point's metrics."""
    return f"{within(point, 0.15)}/{within(point, 0.30)} of {len(point[1])}"


def best_point(points):
    """The point (x, {key: (simulated, measured)}) with the most metrics, then the most within
    30 % (the thesis's acceptance criterion), then within 15 %, then the least squared log
    error. By the error sum alone one metric far off (a TB peak found late on a flat curve,
    DoP +400 %) outweighs several at +100 %: IN-6 at IN-7's factors, 6/8 of 9 within 15/30 %,
    lost to its own point, 2/3 of 9."""
    return min(points, key=lambda h: (-len(h[1]), -within(h, 0.30), -within(h, 0.15), cost(h[1])))


def fit_internode(p, point, x_point, sens, step=2.0):
    """Least squares in x = ln k for internode p, linearised at the realised `point`
    ({key: (simulated, measured)} at x_point) with sensitivities `sens` ({key: {group: S}});
    a step moves each ln k by at most `step` (a trust region: the model is only locally
    log-linear)."""
    names = groups(section(p))
    # A group no sensitivity row has (a start set's tables from before the group existed,
    # `--start-sensitivities`) stays where it is: with no metric to fix it, only the pull
    # would move it, back to the reference.
    free = [j for j, g in enumerate(names) if any(g in row for row in sens.values())]
    keys = [k for k, (sim, meas) in point.items() if sim > 0 and meas > 0 and all(names[j] in sens.get(k, {}) for j in free)]
    if not keys or not free:
        return list(x_point)
    S = np.array([[sens[k][names[j]] for j in free] for k in keys])
    y0 = np.array([math.log(point[k][0]) for k in keys])
    ym = np.array([math.log(point[k][1]) for k in keys])
    x_all = np.array(x_point, dtype=float)
    x0 = x_all[free]

    def resid(x):
        return np.concatenate([y0 + S @ (x - x0) - ym, PULL * x])

    lo = np.maximum([GROUP_BOUNDS.get(names[j], BOUNDS)[0] for j in free], x0 - step)
    hi = np.minimum([GROUP_BOUNDS.get(names[j], BOUNDS)[1] for j in free], x0 + step)
    x_all[free] = least_squares(resid, np.clip(x0, lo + 1e-9, hi - 1e-9), bounds=(lo, hi), loss=LOSS, f_scale=LOSS_SCALE).x
    return x_all.tolist()


def broyden(sens, p, old, new):
    """Rank-one (Broyden) update of internode p's sensitivities from two realised points
    (x, {key: (simulated, measured)}): the secant condition S Δx = Δ ln(metric)."""
    names = groups(section(p))
    dx = np.array(new[0]) - np.array(old[0])
    n2 = float(dx @ dx)
    if n2 < 1e-12:
        return sens
    out = {k: dict(v) for k, v in sens.items()}
    for k, row in sens.items():
        if k in old[1] and k in new[1] and old[1][k][0] > 0 and new[1][k][0] > 0 and len(row) == len(names):
            s = np.array([row[g] for g in names])
            dy = math.log(new[1][k][0] / old[1][k][0])
            s = s + (dy - s @ dx) * dx / n2
            out[k] = dict(zip(names, s.tolist()))
    return out


def ear_suffix():
    """The EC / ED scenario option of EAR_BODY (the reference set's own is per sphere)."""
    return "&ear_restitution=body" if EAR_BODY else ""


def fit_ec(fmu_path, jobs, cache):
    """Ear–sheet restitution per sheet: least squares over real EC runs (both orientations)."""
    table = measured.metrics_table()
    out = {}
    for sheet in ("steel", "polyethylene"):
        specs = [f"EC?sheet={sheet}&orientation={o}&set=reference{ear_suffix()}" for o in ("axial", "radial")]
        meas = [table[("EC", f"bounce_{sheet}_{o}", "mm")][0][0] for o in ("axial", "radial")]

        def resid(x, specs=specs, meas=meas, sheet=sheet):
            o = f"interaction.ear.{sheet}.restitution={float(x[0]):.9g}"
            run_all(fmu_path, jobs, cache, [(s, o) for s in specs])
            sims = [next(iter(values(cache, s, o).values())) for s in specs]
            return np.log(np.array(sims) / np.array(meas))

        sol = least_squares(resid, [0.5], bounds=([0.05], [0.99]), diff_step=[0.02], xtol=1e-4)
        x = float(f"{sol.x[0]:.4f}")  # the value stored; its residuals are re-asked (cached runs)
        pct = [100 * (math.exp(r) - 1) for r in resid([x])]
        out[sheet] = {"restitution": x, "residuals_pct": dict(zip(("axial", "radial"), pct))}
        print(f"EC {sheet}: restitution {x:.4f}, bounce residuals (axial, radial) {pct[0]:+.2f} %, {pct[1]:+.2f} %", flush=True)
    return out


# The shank's E_B in the ED fit: the thesis's calibration (7.2: E_B^SH = 200 MPa), which it took
# from the shank's deformed shape; the detachment force alone fixes one parameter, S_T. With
# Table 5.5's 400 MPa the deck breaks the wedged bond by bending at 159-187 N for S_T 41-55 MPa
# or lets the ear slip (fits 1-14, the fit_note of that time); at 200 MPa the ear slips out of
# its wedge and the bond breaks stretching the shank, 426 / 477 / 552 N at 33 / 36 / 40 MPa.
ED_SHANK_MODULUS = 200e6
ED_SHANK_SOURCE = "7.2: E_B^SH = 200 MPa (the thesis's calibration of the shank)"


def fit_ed(fmu_path, cache, spec_ed="ED?set=reference", extra="", s_start=40e6):
    """Shank–ear tensile strength S_T against the measured detachment force (the peak the
    testing machine recorded, 100 Hz): a secant on ln F(ln S_T) over real ED runs (at most 5),
    the shank and the shank–ear bond at ED_SHANK_MODULUS, `extra` overrides (the fitted EC
    restitution of a reference-set run) in place, from `s_start` (7.2: 40 MPa). Returns
    {"tensile_strength", "shank_modulus", "force", "log_residual", "runs"} or, when no S_T
    comes within 30 %, {"kept_reference": True, "runs"}."""
    target = measured.MEAS["ED"]["pooled_mean_N"]
    shank = ";".join(f"bond_class.{c}.youngs_modulus={ED_SHANK_MODULUS:.9g}" for c in ("shank", "shank_ear"))
    tried = {}  # S_T → F_detach (the secant re-asks its start point)

    def g(ln_s):
        s_t = math.exp(ln_s)
        if s_t not in tried:
            o = ";".join(x for x in (shank, f"bond_class.shank_ear.tensile_strength={s_t:.9g}", extra) if x)
            run_all(fmu_path, 1, cache, [(spec_ed, o)])
            tried[s_t] = values(cache, spec_ed, o)[("ED", "F_detach", "N")]
            print(f"  ED S_T {s_t / 1e6:.2f} MPa: F_detach {tried[s_t]:.1f} N", flush=True)
        return math.log(tried[s_t] / target)

    x0 = math.log(s_start)
    g0 = g(x0)
    x1 = x0 - g0  # F ∝ S_T as the first guess
    try:
        root_scalar(g, x0=x0, x1=x1, method="secant", xtol=0.005, maxiter=4)
    except (RuntimeError, ValueError, ZeroDivisionError):
        pass
    s_best, f_best = min(tried.items(), key=lambda t: abs(math.log(t[1] / target)))
    runs = [[round(a / 1e6, 3), round(b, 2)] for a, b in sorted(tried.items())]
    if abs(math.log(f_best / target)) > math.log(1.3):
        # No strength brings the detachment force within 30 %: the force is not a smooth
        # function of S_T here (a jump between mechanisms), so keep Table 5.5 and report.
        print(f"  ED: no S_T within 30 % of {target} N (best {f_best:.0f} N); Table 5.5 value kept", flush=True)
        return {"kept_reference": True, "runs": runs}
    print(f"  ED: S_T {s_best / 1e6:.3f} MPa gives {f_best:.1f} N ({100 * (f_best / target - 1):+.1f} %)", flush=True)
    return {"tensile_strength": s_best, "shank_modulus": ED_SHANK_MODULUS, "force": f_best,
            "log_residual": math.log(f_best / target), "runs": runs}


def ed_tables(ed, command):
    """The TOML lines of the fitted [bond_class.shank] and [bond_class.shank_ear] tables: the
    reference tables with the fitted E_B (both) and S_T (shank–ear), the result and the command."""
    pct = 100 * (ed["force"] / measured.MEAS["ED"]["pooled_mean_N"] - 1)
    fitted = {
        "shank": {"source": f"{ED_SHANK_SOURCE}; Table 5.5: nu 0.2; assumption 5 (unbreakable)",
                  "youngs_modulus": ed["shank_modulus"]},
        "shank_ear": {"source": "fitted: S_T to the ED detachment force 457.3 N (4.2.6) by a secant over real ED runs; E_B as the "
                                "shank (7.2; the thesis varies shank and shank-ear E_B as one parameter, Table 5.6); Table 5.5: "
                                "nu 0.2, zeta_T 0.0, Lambda 1.0; assumptions 6, 7",
                      "youngs_modulus": ed["shank_modulus"], "tensile_strength": ed["tensile_strength"]},
    }
    lines = []
    for cls, values in fitted.items():
        lines.append(f"[bond_class.{cls}]")
        lines += [f"{k} = {fmt(values.get(k, v))}" for k, v in bond_ref(cls).items()]
        lines.append("")
    lines[-1:] = [f"detachment_force_N = {ed['force']:.2f}", f"residual_pct = {pct:+.2f}",
                  f"secant_runs = {fmt([[float(a), float(b)] for a, b in ed['runs']])}",
                  'secant_runs_note = "[S_T MPa, recorded detachment force N] of each ED run of the fit"',
                  f"command = {fmt(command)}", ""]
    return lines


def replace_tables(text, names, lines):
    """`text` with the tables `names` (consecutive, in this order) replaced by `lines`."""
    start = text.index(f"[{names[0]}]")
    end = text.index(f"[{names[-1]}]")
    end = text.find("\n[", end + 1)
    end = len(text) if end < 0 else end + 1
    return text[:start] + "\n".join(lines) + "\n" + text[end:].lstrip("\n")


HEADER_KEPT = "# Everything not listed per internode, under [interaction.ear_*] or in the shank tables is the reference set"
HEADER_KEPT_BEFORE_ED = "# Everything not listed per internode or under [interaction.ear_*] is the reference set"


def rewrite_ed(path, ed, command):
    """Replace the shank tables of a fitted set in place (`--ed-only`)."""
    if ed.get("kept_reference"):
        raise SystemExit(f"ED: no shank-ear strength within 30 % (runs {ed['runs']}); {path} left as it is")
    text = path.read_text().replace(HEADER_KEPT_BEFORE_ED, HEADER_KEPT, 1)
    path.write_text(replace_tables(text, ["bond_class.shank", "bond_class.shank_ear"], ed_tables(ed, command)))
    print(f"rewrote the shank tables of {path}")


def tool_contact_at_reference(x_start, fitted):
    """`--tool-contact-at-reference`: ln k of skin_geometry_contact = −ln k of skin_particles
    (within its bounds) for the fitted Section A internodes, so their skin–tool contacts start
    at Table 5.4's E_P while the skin's contacts with itself and the core keep the fitted soft
    one. The fits before started this factor at 1 and halved it for its sensitivity, and saw
    no lever: TB DoP only moves from about ×10 up (docs/calibration.md)."""
    names = groups("A")
    i, j = names.index("skin_geometry_contact"), names.index("skin_particles")
    lo, hi = GROUP_BOUNDS["skin_geometry_contact"]
    out = dict(x_start)
    for p in fitted:
        if section(p) == "A":
            x = list(x_start[p])
            x[i] = min(max(-x[j], lo), hi)
            out[p] = x
    return out


def parse_point(option, spec, x_start, fitted, allow_yield=False):
    """`P:GROUP=K[,GROUP=K…]` of `option` → (p, x, ε, h): internode p's ln k with those group
    factors (its other groups from `x_start`), and with `allow_yield` a `skin_yield_strain=E`
    (0 = elastic) and a `skin_hardening=H` (the hinge's plastic modulus / E_B, > −1; < 0
    softens) among them (each None when not given: the start set's)."""
    p_text, sep, assigns = spec.partition(":")
    try:
        p = int(p_text.strip().removeprefix("IN-"))
    except ValueError:
        p = None
    if not sep or p is None:
        raise SystemExit(f"{option} {spec}: expected P:GROUP=K[,GROUP=K…], e.g. 9:skin_longitudinal=0.07")
    if p not in fitted:
        raise SystemExit(f"{option} {spec}: IN-{p} is not fitted (--internodes)")
    names = groups(section(p))
    x, eps, h = list(x_start[p]), None, None
    for a in assigns.split(","):
        g, _, k_text = (v.strip() for v in a.partition("="))
        try:
            k = float(k_text)
        except ValueError:
            k = float("nan")
        if allow_yield and g == "skin_yield_strain":
            if not 0.0 <= k < 1.0:
                raise SystemExit(f"{option} {spec}: skin_yield_strain = {k_text!r}: a strain from 0 (elastic) to below 1")
            eps = k
            continue
        if allow_yield and g == "skin_hardening":
            if not -1.0 < k < 1.0:  # H > −E_B (bond/plasticity.rs)
                raise SystemExit(f"{option} {spec}: skin_hardening = {k_text!r}: a plastic modulus / E_B above -1 and below 1")
            h = k
            continue
        if g not in names:
            raise SystemExit(f"{option} {spec}: {g!r} is not a group of Section {section(p)} ({', '.join(names)}"
                             + (", or skin_yield_strain, skin_hardening" if allow_yield else "") + ")")
        lo, hi = GROUP_BOUNDS.get(g, BOUNDS)
        if not (k > 0 and lo <= math.log(k) <= hi):
            raise SystemExit(f"{option} {spec}: {g} = {k_text!r}: a factor must be a number within its bounds "
                             f"{math.exp(lo):.3g}…{math.exp(hi):.3g}")
        x[names.index(g)] = math.log(k)
    return p, x, eps, h


def start_at(x_start, specs, fitted):
    """`--start-at P:GROUP=K,...`: internode P's fit starts with these group factors k (its
    other groups from `x_start`). For a start across a jump the linearised fit does not cross:
    IN-9's measured TB collapse needs a brittle longitudinal skin (failure strain below the
    reference's), and the start set's is ductile (docs/calibration.md)."""
    out = dict(x_start)
    for spec in specs:
        p, x, *_ = parse_point("--start-at", spec, out, fitted)
        if p in START_FROM:
            raise SystemExit(f"--start-at {spec}: IN-{p} has a start already ({START_FROM[p]})")
        out[p] = x
        START_FROM[p] = f"--start-at {spec.strip()}"
    return out


def candidate_points(x_start, yield_grid, tries, fitted):
    """The points a no-fit step runs besides each fitted internode's start: {p: [(name, x, ε, h)]},
    first the `--skin-yield-strains` grid at the start factors (`skin_yield_<ε>`), then p's
    `--try` points in order (`try_<n>`; ε, h None = the start set's yield strain, hardening).
    A hardening needs a yield strain (given, or the start set's)."""
    out = {p: [(f"skin_yield_{v:g}".replace(".", "p"), x_start[p], v, None) for v in yield_grid] for p in fitted}  # bare TOML keys
    for spec in tries:
        p, x, eps, h = parse_point("--try", spec, x_start, fitted, allow_yield=True)
        if h and not (YIELD_STRAIN.get(p) if eps is None else eps):
            raise SystemExit(f"--try {spec}: skin_hardening needs a yield strain (skin_yield_strain=E; IN-{p}'s start is elastic)")
        n = sum(name.startswith("try_") for name, *_ in out[p]) + 1
        out[p].append((f"try_{n}", x, eps, h))
        TRIED.setdefault(p, {})[f"try_{n}"] = spec.strip()
    return out


def start_has_pith(path):
    """Whether a fitted set models the Section B pith (`[model] section_b_pith`)."""
    return start_model_switch(path, "section_b_pith")


def start_model_switch(path, key):
    """Whether a fitted set switches `[model] key` on."""
    with open(path, "rb") as f:
        return bool(tomllib.load(f).get("model", {}).get(key, False))


def model_lines(pith, ear_body):
    """The [model] table of the switches that are on (none: no table)."""
    if not (pith or ear_body):
        return []
    what = ([("the Section B pith of data/plant.toml [structure.section_B_pith]", "--pith")] if pith else []) + \
        ([("the ear's restitution as one body (core ClumpRestitution::Body)", "--ear-body-restitution")] if ear_body else [])
    lines = ["[model]", f'source = "ours, not the thesis: {"; ".join(w for w, _ in what)} (python -m maizedem.calibrate '
             + " ".join(o for _, o in what) + ')"']
    return lines + (["section_b_pith = true"] if pith else []) + (["ear_body_restitution = true"] if ear_body else []) + [""]


def start_fit_values(path, key):
    """{p: value} of `[fit.IN-p] key` in a fitted set, for the internodes that have it:
    key "skin_yield_strain" → ε_y of the elastic–plastic skins, "skin_hardening" → h of the
    hinges that harden or soften."""
    with open(path, "rb") as f:
        t = tomllib.load(f)
    return {p: t["fit"][f"IN-{p}"][key] for p in range(1, 11) if key in t.get("fit", {}).get(f"IN-{p}", {})}


def previous_fit(path):
    """A fitted set to start from (`--start`): ln k per internode for the groups (0 for a group
    it did not fit; a Section B core it did not fit starts at the geometric mean of its Section A
    core factors), its EC restitutions and its ED result, so neither is fitted again."""
    with open(path, "rb") as f:
        t = tomllib.load(f)
    x = {}
    core_a = [math.log(t["fit"][f"IN-{p}"]["factors"]["core"]) for p in SECTION_A if "core" in t["fit"][f"IN-{p}"]["factors"]]
    for p in range(1, 11):
        k = t["fit"][f"IN-{p}"]["factors"]
        x[p] = [math.log(k[g]) if g in k else (sum(core_a) / len(core_a) if g == "core" and core_a else 0.0)
                for g in groups(section(p))]
    ec = {sheet: {k: v for k, v in t["interaction"][key].items() if k in ("restitution", "residuals_pct", "command")}
          for sheet, key in (("steel", "ear_steel"), ("polyethylene", "ear_polyethylene")) if key in t["interaction"]}
    sh = t["bond_class"]["shank_ear"]
    if "fit_note" in sh:  # kept Table 5.5: carry the scan over
        runs = json.loads(sh["fit_note"].split("= ", 1)[1].split("]]", 1)[0] + "]]")
        ed = {"tensile_strength": sh["tensile_strength"], "kept_reference": True, "runs": runs}
    elif "secant_runs" in sh:  # fitted (fit_ed): carried over with its own command
        ed = {"tensile_strength": sh["tensile_strength"], "shank_modulus": t["bond_class"]["shank"]["youngs_modulus"],
              "force": sh["detachment_force_N"], "runs": sh["secant_runs"], "command": sh["command"]}
    else:
        ed = None
    chain = t["fit"].get("previous_commands", []) + [t["fit"]["command"]]
    return x, ec, ed, chain


def start_sensitivities(path):
    """The [fit.sensitivity.*] tables of a fitted set, {section: {(e, q, None): {group: S}}}:
    a fit of some sections keeps the others' tables in the set it writes."""
    with open(path, "rb") as f:
        t = tomllib.load(f)
    unit = {(e, q): u for e, q, u in measured.metrics_table()}  # the file names a row without its unit

    def key(name):
        e, q = name.split(".", 1)
        return (e, q, unit.get((e, q)))
    return {sec: {key(name): {g: v for g, v in row.items() if g != "sum"} for name, row in table.items()}
            for sec, table in t.get("fit", {}).get("sensitivity", {}).items()}


def toml_float(v):
    """6 significant digits, always a TOML float (1.0, not the integer 1)."""
    t = f"{v:.6g}"
    return t if any(c in t for c in ".en") else t + ".0"


def fmt(v):
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, float):
        return toml_float(v) if math.isfinite(v) else '"inf"'
    if isinstance(v, list):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return str(v)


EC_TABLES = (("steel", "ear_steel"), ("polyethylene", "ear_polyethylene"))


def ec_table(sheet, key, fit):
    """The TOML lines of one fitted ear–sheet interaction."""
    lines = [f"[interaction.{key}]",
             f'source = "fitted: EC bounce heights on {sheet}, axial and radial (4.2.6), scipy least_squares"',
             f"restitution = {fit['restitution']:.4f}", "static_friction = 0.9", "rolling_friction = 0.01"]
    if "residuals_pct" in fit:
        lines.append("residuals_pct = { " + ", ".join(f"{o} = {v:+.2f}" for o, v in fit["residuals_pct"].items()) + " }")
    if "command" in fit:
        lines.append(f"command = {fmt(fit['command'])}")
    return lines


def rewrite_ec(path, ec, command, ear_body=False):
    """Replace the [interaction.ear_*] tables of a fitted set in place (`--ec-only`): the
    rest of the set, its fit and its header stay as they are; with `ear_body` (fitted as
    one body) its [model] table also switches `ear_body_restitution` on."""
    text = path.read_text()
    if ear_body:
        parsed = tomllib.loads(text)
        model = parsed.get("model", {})
        lines = model_lines(model.get("section_b_pith", False), True)
        # The rest of the set stays, and with it how its mesh contacts were counted.
        if model.get("mesh_contacts_per_triangle"):
            lines[-1:-1] = ["mesh_contacts_per_triangle = true"] + \
                ([f"mesh_contacts_note = {fmt(model['mesh_contacts_note'])}"] if "mesh_contacts_note" in model else [])
        if "model" in parsed:
            text = replace_tables(text, ["model"], lines)
        else:
            text = text.replace("[interaction.ear_steel]", "\n".join(lines) + "\n[interaction.ear_steel]", 1)
    for sheet, key in EC_TABLES:
        text = replace_tables(text, [f"interaction.{key}"], ec_table(sheet, key, dict(ec[sheet], command=command)) + [""])
    path.write_text(text)
    print(f"rewrote the EC tables of {path}")


def toml_tables(text, name):
    """The text of table [name] and its sub-tables [name.*], in file order (each ending in a
    blank line): how a partial fit carries an internode it did not fit over verbatim."""
    out, keep = [], False
    for line in text.splitlines():
        if line.startswith("["):
            header = line.strip().strip("[]")
            keep = header == name or header.startswith(name + ".")
        if keep:
            out.append(line)
    return out


def plastic_line(p, e_b):
    """The `plastic = {...}` line of internode p's skin_longitudinal table at YIELD_STRAIN[p]
    (and SKIN_HARDENING[p])."""
    h = SKIN_HARDENING.get(p, 0.0)
    return (f"plastic = {{ yield_stress = {toml_float(YIELD_STRAIN[p] * e_b)}, hardening_modulus = {toml_float(h * e_b)} }}  "
            f"# ours (7.3: the missing plastic hinge): yield strain {YIELD_STRAIN[p]:g} x E_B, "
            + validate.hardening_words(h))


def with_yield(block, p, start_text):
    """Internode p's tables as the start set wrote them (`block`, lines), its skin_longitudinal
    `plastic` line replaced by the one of YIELD_STRAIN[p] (or dropped: elastic)."""
    start = tomllib.loads(start_text)
    fit = start.get("fit", {}).get(f"IN-{p}", {})
    if (fit.get("skin_yield_strain"), fit.get("skin_hardening")) == (YIELD_STRAIN.get(p), SKIN_HARDENING.get(p)):
        return list(block)  # the start set's own hinge: its line as written (not re-derived at 6 digits)
    e_b = start["internode"][f"IN-{p}"]["skin_longitudinal"]["youngs_modulus"]
    out, inside = [], False

    def close_table():  # the plastic line goes last in the skin_longitudinal table
        if inside and p in YIELD_STRAIN:
            while out and not out[-1].strip():
                out.pop()
            out.extend([plastic_line(p, e_b), ""])

    for line in block + ["["]:  # a sentinel header closes the last table
        if line.startswith("["):
            close_table()
            inside = line.strip() == f"[internode.IN-{p}.skin_longitudinal]"
        if not (inside and line.startswith("plastic")):
            out.append(line)
    return out[:-1]


def point_names(n, first_tag, own_first, candidates=()):
    """Names of the n points of an internode's history: [start_set,] first_tag, [candidates,]
    iteration_0, … (`own_first`: the history begins with the start set's own point;
    `candidates`: the names of the no-fit step's points, `candidate_points`)."""
    head = ["start_set", first_tag] if own_first else [first_tag]
    return (head + list(candidates) + [f"iteration_{k}" for k in range(n)])[:n]


def write_set(factors, ec, ed, sens, history, command, best, first_tag="reference", chain=(), kept=None, own_first=(),
              verbatim=(), candidates=None):
    """calibrated-coarse.toml: the reference set with per-internode values and the fit.
    `kept` = (start set text, internodes not fitted): their [internode.IN-p] and [fit.IN-p]
    tables are copied from the start set as they are (re-deriving them from factors read
    back at 6 digits moved IN-9's E_B in the 6th digit and its SC force by 2 %). The histories of
    the internodes in `own_first` begin with the start set's own point (`point_names`); those in
    `verbatim` are stored there, so their [internode.IN-p] tables are copied too."""
    ref_text = (measured.DATA / "parameters" / "reference.toml").read_text()
    _, _, body = ref_text.partition("\nschema_version = 1\n")
    lines = [
        f"# maizedem — parameter set CALIBRATED FOR THE COARSE (default) RESOLUTION; generated by",
        f"# `{command}` on {datetime.date.today()} — do not edit by hand, rerun the command.",
        HEADER_KEPT,
        "# (Tables 5.4, 5.5), copied below unchanged. Factors and residuals are in [fit].",
        "",
        "schema_version = 1",
    ]
    body = body.replace('name = "reference"', f'name = "{SET_NAME}"', 1)
    body = body.replace('title = "Reference model parameters, Kovacs 2019"',
                        'title = "Reference parameters refitted for the coarse resolution (python -m maizedem.calibrate)"', 1)
    body = body.replace('resolution = "thesis (Table 5.1)"', 'resolution = "coarse (the default: skin rings 20 / 12)"', 1)
    if ed and ed.get("kept_reference"):
        sec = body.index("[bond_class.shank_ear]")
        end = body.index("\n[", sec + 1)
        body = body[:end] + (f"\nfit_note = \"not refitted: no S_T gave the ED detachment force 457.3 N within 30 % "
                             f"(secant runs [S_T MPa, F N] = {ed['runs']}: the deck either breaks the wedged bond by bending "
                             f"or lets the ear slip and stretch the shank, nothing between); Table 5.5 kept\"") + body[end:]
    elif ed:
        body = replace_tables(body, ["bond_class.shank", "bond_class.shank_ear"], ed_tables(ed, ed.get("command", command)))
    lines.append(body.rstrip())
    lines.append("")
    lines += model_lines(PITH, EAR_BODY)
    for sheet, key in EC_TABLES:
        if sheet in ec:
            lines += ec_table(sheet, key, ec[sheet]) + [""]
    start_text, not_fitted = kept or ("", ())
    for p in sorted(factors):
        if p in not_fitted:
            lines += toml_tables(start_text, f"internode.IN-{p}")
            continue
        if p in verbatim:  # the start set's text, with this fit's yield strain
            lines += with_yield(toml_tables(start_text, f"internode.IN-{p}"), p, start_text)
            continue
        k = {g: math.exp(x) for g, x in factors[p].items()}
        values = entries(p, k)  # the same rule as the fitting runs
        e_skin = k.get("skin_particles", 1.0) * REF["material"]["stalk_skin"]["youngs_modulus"]
        lines += [f"[internode.IN-{p}]", f'source = "fitted (python -m maizedem.calibrate); factors in [fit.IN-{p}]"',
                  f"skin_particle_youngs_modulus = {e_skin:.6g}"]
        if f"material.core.IN-{p}.youngs_modulus" in values:  # groups core x core_particles
            lines.append(f"core_particle_youngs_modulus = {values[f'material.core.IN-{p}.youngs_modulus']:.6g}")
        if "skin_geometry_contact" in k:
            lines.append(f"skin_geometry_modulus_scale = {k['skin_geometry_contact']:.6g}")
        lines.append("")
        for cls, g in (("skin_longitudinal", "skin_longitudinal"), ("skin_transversal", "skin_transversal"),
                       ("core", "core"), ("skin_core", "core")):
            if g not in k:
                continue
            r = bond_ref(cls)
            lines.append(f"[internode.IN-{p}.{cls}]")
            extra = (f", E_B also x {k['skin_longitudinal_stiffness']:.4f} (group skin_longitudinal_stiffness)"
                     if cls == "skin_longitudinal" and "skin_longitudinal_stiffness" in k else "")
            lines.append(f'source = "reference [bond_class.{cls}] with E_B and strengths x {k[g]:.4f} (group {g}){extra}"')
            for f in ("youngs_modulus", "tensile_strength", "shear_strength", "compressive_strength"):
                lines.append(f"{f} = {fmt(values.get(f'bond_class.{cls}.IN-{p}.{f}', r[f]))}")
            for f in ("poisson_ratio", "strength_cov", "radius_multiplier"):
                lines.append(f"{f} = {fmt(r[f])}")
            if cls == "skin_longitudinal" and p in YIELD_STRAIN:
                lines.append(plastic_line(p, values.get(f"bond_class.{cls}.IN-{p}.youngs_modulus", r["youngs_modulus"])))
            lines.append("")
    lines += ["[fit]", f"command = {fmt(command)}"]
    if chain:  # a warm start: the commands that made the start set, oldest first
        lines += [f"previous_commands = {fmt(list(chain))}",
                  'previous_note = "run each command in turn on the set the one before wrote (git history of this file); factors_start per internode is the point this fit started from"']
    if candidates:
        lines.append('step = "no fit step (--skin-yield-strains, --try): each fitted internode ran at its start point and its '
                     'candidates; the stored point is best_point of these (residuals below)"')
    lines += ['method = "chord Gauss-Newton on ln(metric): sensitivities from k = 0.5 runs, scipy.optimize.least_squares per internode"',
              f"perturbation = {PERTURBATION}", f"pull_towards_reference = {PULL}",
              f"loss = {fmt(LOSS)}", f"loss_scale = {toml_float(LOSS_SCALE)}",
              f"bounds_k = [{math.exp(BOUNDS[0]):.3g}, {math.exp(BOUNDS[1]):.3g}]",
              "bounds_k_by_group = { " + ", ".join(f"{g} = [{math.exp(a):.3g}, {math.exp(b):.3g}]" for g, (a, b) in GROUP_BOUNDS.items()) + " }",
              "sensitivity_internodes = " + fmt([f"{sec}: IN-{p}" for sec, p in SENSITIVITY_INTERNODE.items()])]
    if len(SEEDS) > 1:
        lines.append(f"seeds = {list(SEEDS)}")
        lines.append('seeds_note = "every point of this fit ran at these seeds; its residuals are of the mean of the '
                     'features over them (the sensitivities ran at the first seed)"')
    lines.append("")
    for sec, table in sens.items():
        lines.append(f"[fit.sensitivity.{sec}]")
        for (e, q, u), row in sorted(table.items()):
            lines.append(f'"{e}.{q}" = {{ {", ".join(f"{g} = {v:.4f}" for g, v in row.items())}, sum = {homogeneity(row):.4f} }}')
        lines.append("")
    for p in sorted(factors):
        if p in not_fitted:
            lines += toml_tables(start_text, f"fit.IN-{p}")
            continue
        lines.append(f"[fit.IN-{p}]")
        lines.append("factors = { " + ", ".join(f"{g} = {toml_float(math.exp(x))}" for g, x in factors[p].items()) + " }")
        if p in YIELD_STRAIN:
            lines.append(f"skin_yield_strain = {toml_float(YIELD_STRAIN[p])}")
            if p in SKIN_HARDENING:
                lines.append(f"skin_hardening = {toml_float(SKIN_HARDENING[p])}")
        if first_tag == "start":  # the point the fit started from (the previous set), to reproduce it
            x0 = history[p][1 if p in own_first else 0][0]
            lines.append("factors_start = { " + ", ".join(f"{g} = {toml_float(math.exp(x))}" for g, x in zip(groups(section(p)), x0)) + " }")
            if p in START_FROM:
                lines.append(f"start_from = {fmt(START_FROM[p])}")
        if p in TRIED:
            lines.append("tried = { " + ", ".join(f"{n} = {fmt(t)}" for n, t in TRIED[p].items()) + " }")
        for name, (x, h) in zip(point_names(len(history[p]), first_tag, p in own_first, (candidates or {}).get(p, ())), history[p]):
            res = ", ".join(f'"{e}.{q}" = {100 * (s / m - 1):+.1f}' for (e, q, u), (s, m) in sorted(h.items()))
            tag = name + ("_stored" if h is best[p][1] else "")
            lines.append(f"residuals_pct_{tag} = {{ {res} }}")
        lines.append("")
    OUT_TOML.write_text("\n".join(lines) + "\n")
    print(f"wrote {OUT_TOML}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default=None)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--iterations", type=int, default=2, help="realised fit iterations after the first linearisation")
    ap.add_argument("--resolution", default="coarse")
    ap.add_argument("--cache", default=str(fmu.REPO / "out" / "calibration" / "runs.json"))
    ap.add_argument("--start", default=None, help="a fitted set (TOML) to start from instead of the reference set; "
                    "its EC and ED results are kept")
    ap.add_argument("--pith", action="store_true", help="model the Section B pith (ours, not the thesis); implied by a start set with it")
    ap.add_argument("--ear-body-restitution", action="store_true", help="fit EC and ED with the ear's restitution as one "
                    "body (ours, not the thesis: the set's [model] ear_body_restitution); implied by a start set, or with "
                    "--ec-only / --ed-only by the rewritten set, with it")
    ap.add_argument("--internodes", default=None, help="fit only these (e.g. 6,7,8,9,10); the others keep the start set's factors")
    ap.add_argument("--neighbour-starts", action="store_true", help="with --start: each fitted internode also tries "
                    "its same-section neighbours' factors and starts from the best of them")
    ap.add_argument("--tool-contact-at-reference", action="store_true", help="with --start: the fitted Section A "
                    "internodes start with skin_geometry_contact = 1 / skin_particles (the skin–tool contacts at "
                    "Table 5.4's E_P, the skin's own contacts at the fitted one)")
    ap.add_argument("--start-at", action="append", default=[], metavar="P:GROUP=K,...",
                    help="with --start: internode P's fit starts at these group factors (its other groups from the "
                    "start set); the start set's own point stays a candidate; repeat per internode")
    ap.add_argument("--loss", choices=LOSSES, default="linear", help="loss of the least-squares step (scipy's; "
                    "the robust ones turn at a 15 %% residual, LOSS_SCALE): cauchy lets a metric the model cannot reach go")
    ap.add_argument("--skin-yield-strains", default=None, metavar="E1,E2,...",
                    help="with --start, instead of the fit step: each fitted internode is run at its start factors with "
                    "elastic-plastic skin_longitudinal bonds at each yield strain (sigma_y = eps_y E_B) and stores the best "
                    "(best_point) of these and its start point")
    ap.add_argument("--try", dest="try_points", action="append", default=[], metavar="P:GROUP=K,...",
                    help="with --start, instead of the fit step: also run internode P at these group factors (the others "
                    "from the start set; skin_yield_strain=E sets its yield strain, 0 elastic; skin_hardening=H its plastic "
                    "modulus / E_B, < 0 softens) as a candidate for its "
                    "stored point; repeatable, also per internode; combines with --skin-yield-strains")
    ap.add_argument("--seeds", default="0", metavar="K,K,...", help="run every realised point at these seeds and fit "
                    "the mean of their features (the sensitivities at the first seed only); default 0")
    ap.add_argument("--start-sensitivities", action="store_true", help="with --start: no sensitivity runs; the start "
                    "set's [fit.sensitivity.*] tables are the first linearisation (a group they lack stays at its start value)")
    ap.add_argument("--ec-only", action="store_true", help="refit only the ear-sheet restitutions (EC) and rewrite those "
                    "tables of data/parameters/calibrated-coarse.toml in place")
    ap.add_argument("--ed-only", action="store_true", help="refit only the shank-ear tensile strength (ED; shank E_B of "
                    "7.2) and rewrite the shank tables of data/parameters/calibrated-coarse.toml in place")
    args = ap.parse_args(argv)
    if args.ec_only and args.ed_only:
        raise SystemExit("--ec-only and --ed-only: one at a time (each rewrites its own tables)")
    global PITH, LOSS, EAR_BODY, SEEDS
    try:
        SEEDS = tuple(int(v) for v in args.seeds.split(","))
    except ValueError:
        raise SystemExit(f"--seeds {args.seeds}: give seeds, e.g. 0,1,2") from None
    if not SEEDS or min(SEEDS) < 0 or len(set(SEEDS)) != len(SEEDS):
        raise SystemExit(f"--seeds {args.seeds}: distinct non-negative seeds")
    if args.start_sensitivities and not args.start:
        raise SystemExit("--start-sensitivities needs --start (the set whose sensitivity tables are used)")
    PITH = args.pith or bool(args.start and start_has_pith(args.start))
    in_place = args.ec_only or args.ed_only
    EAR_BODY = args.ear_body_restitution or bool(args.start and start_model_switch(args.start, "ear_body_restitution")) \
        or bool(in_place and start_model_switch(OUT_TOML, "ear_body_restitution"))
    LOSS = args.loss
    if args.internodes and not args.start:
        raise SystemExit("--internodes needs --start (the set the other internodes keep)")
    if args.neighbour_starts and not args.start:
        raise SystemExit("--neighbour-starts needs --start (the neighbours' factors come from it)")
    if args.tool_contact_at_reference and not args.start:
        raise SystemExit("--tool-contact-at-reference needs --start (its skin_particles factors)")
    if args.start_at and not args.start:
        raise SystemExit("--start-at needs --start (the set the other groups and internodes come from)")
    if args.neighbour_starts and (args.tool_contact_at_reference or args.start_at):
        raise SystemExit("--neighbour-starts with --tool-contact-at-reference or --start-at: choose one start rule")
    yield_grid = []
    if args.skin_yield_strains:
        try:
            yield_grid = [float(v) for v in args.skin_yield_strains.split(",")]
        except ValueError:
            raise SystemExit(f"--skin-yield-strains {args.skin_yield_strains}: give yield strains, e.g. 0.045,0.03")
        if not all(0.0 < v < 1.0 for v in yield_grid) or len(set(yield_grid)) != len(yield_grid):
            raise SystemExit(f"--skin-yield-strains {args.skin_yield_strains}: distinct strains between 0 and 1")
    no_fit = bool(yield_grid or args.try_points)
    if no_fit:
        what = "--skin-yield-strains" if yield_grid else "--try"
        if not args.start:
            raise SystemExit(f"{what} needs --start (the factors the candidates are run at)")
        if args.neighbour_starts or args.tool_contact_at_reference or args.start_at:
            raise SystemExit(f"{what} is a step of its own (no fit): without --neighbour-starts, "
                             "--tool-contact-at-reference or --start-at")
    fitted = sorted({int(v.strip().removeprefix("IN-")) for v in args.internodes.split(",")}) if args.internodes else list(range(1, 11))
    if not set(fitted) <= set(range(1, 11)):
        raise SystemExit(f"--internodes {args.internodes}: internodes are 1…10")
    shown = [a for a in (argv if argv is not None else sys.argv[1:])]
    for opt in ("--fmu", "--cache"):  # machine-local paths: not part of the reproducing command
        while opt in shown:
            i = shown.index(opt)
            del shown[i:i + 2]
    command = "python -m maizedem.calibrate" + "".join(f" {a}" for a in shown)
    cache_path = pathlib.Path(args.cache)
    cache_path.parent.mkdir(parents=True, exist_ok=True)
    path = pathlib.Path(args.fmu) if args.fmu else fmu.build()
    cache = Cache(cache_path, hashlib.sha256(path.read_bytes()).hexdigest())
    if args.ec_only:
        rewrite_ec(OUT_TOML, fit_ec(path, args.jobs, cache), command, ear_body=EAR_BODY)
        return 0
    if args.ed_only and EAR_BODY and not start_model_switch(OUT_TOML, "ear_body_restitution"):
        raise SystemExit(f"--ed-only --ear-body-restitution: {OUT_TOML} does not say ear_body_restitution; "
                         "refit EC first (--ec-only --ear-body-restitution), rebuild the FMU, then --ed-only")
    if args.ed_only:  # the shipped set's EC restitution is in the FMU's calibrated-coarse
        rewrite_ed(OUT_TOML, fit_ed(path, cache, spec_ed=f"ED?set={SET_NAME}"), command)
        return 0
    internodes = list(range(1, 11))
    if args.start:
        x_start, ec, ed, chain = previous_fit(args.start)
        x_set = x_start  # the start set's own factors
        YIELD_STRAIN.update(start_fit_values(args.start, "skin_yield_strain"))
        SKIN_HARDENING.update(start_fit_values(args.start, "skin_hardening"))
        if args.tool_contact_at_reference:
            x_start = tool_contact_at_reference(x_start, fitted)
        x_start = start_at(x_start, args.start_at, fitted)
        cands = candidate_points(x_start, yield_grid, args.try_points, fitted) if no_fit else {}
    else:
        x_start, chain = {p: [0.0] * len(groups(section(p))) for p in internodes}, []

    def as_factors(p, x):
        return {g: math.exp(v) for g, v in zip(groups(section(p)), x)} if any(x) else {}

    def realise(p, x):
        return point_runs(p, as_factors(p, x), args.resolution)

    print(f"1. baseline ({'the start set ' + args.start if args.start else 'reference set'})", flush=True)
    run_all(path, args.jobs, cache, [r for p in fitted for r in realise(p, x_start[p])])
    sections = {section(p) for p in fitted}
    if no_fit or args.start_sensitivities:  # no sensitivity runs: the start set's tables
        sens = {}
    else:
        print("2. sensitivities", flush=True)
        centers = {sec: as_factors(p, x_start[p]) for sec, p in SENSITIVITY_INTERNODE.items() if sec in sections}
        run_all(path, args.jobs, cache, sensitivity_runs(centers, args.resolution))
        sens = sensitivities(cache, args.resolution, centers)
    if args.start:  # the sections not refitted keep their tables
        for sec, table in start_sensitivities(args.start).items():
            sens.setdefault(sec, table)
    for sec, table in sens.items():
        for key, row in sorted(table.items()):
            print(f"  {sec} {key[0]} {key[1]}: " + ", ".join(f"{g} {v:+.3f}" for g, v in row.items()) + f"  (sum {homogeneity(row):.3f})")
    if args.start:
        print("3. EC restitution and ED strength: carried over from the start set", flush=True)
    else:
        print("3. EC restitution", flush=True)
        ec = fit_ec(path, args.jobs, cache)
        print("3b. ED shank-ear tensile strength", flush=True)
        ed = fit_ed(path, cache, spec_ed="ED?set=reference" + ear_suffix(), extra=f"interaction.ear.steel.restitution={ec['steel']['restitution']:.9g}" if "steel" in ec else "")

    # history[p] = [(x, {key: (simulated, measured)})], the first at the start (reference) set
    # (only the fitted internodes: the others' tables are copied from the start set)
    history = {p: [(x_start[p], measured_point(p, collect(cache, realise(p, x_start[p]))))] for p in fitted}
    if args.neighbour_starts:
        print("3c. neighbour starts", flush=True)
        tries = {p: neighbour_starts(p, x_start) for p in fitted}
        run_all(path, args.jobs, cache, [r for p in fitted for _, x in tries[p] for r in realise(p, x)])
        for p in fitted:
            points = [history[p][0]] + [(x, measured_point(p, collect(cache, realise(p, x)))) for _, x in tries[p]]
            chosen = best_point(points)
            names = ["own"] + [f"IN-{q}" for q, _ in tries[p]]
            print(f"  IN-{p}: " + ", ".join(f"{n} {point_score(h)}" for n, h in zip(names, points))
                  + f" -> starts from {names[points.index(chosen)]}", flush=True)
            history[p][0] = chosen
            START_FROM[p] = f"{names[points.index(chosen)]} (--neighbour-starts: " + ", ".join(
                f"{n} {point_score(h)}" for n, h in zip(names, points)) + ")"
    own_first = []
    if args.tool_contact_at_reference or args.start_at:
        # the start set's own point stays a candidate for the stored point (a changed start
        # must not lose what the set had): first in each history, named start_set
        own_first = [p for p in fitted if x_start[p] != x_set[p]]
        print("3d. the start set's own points (candidates)", flush=True)
        run_all(path, args.jobs, cache, [r for p in own_first for r in realise(p, x_set[p])])
        for p in own_first:
            history[p].insert(0, (x_set[p], measured_point(p, collect(cache, realise(p, x_set[p])))))
    candidates = {}  # p → names of the points after its start (the no-fit candidate step)
    if no_fit:
        print("3e. candidates at the start: " + ", ".join(f"IN-{p} " + "/".join(c[0] for c in cs) for p, cs in cands.items() if cs), flush=True)
        run_all(path, args.jobs, cache, [r for p in fitted for _, x, v, h in cands[p]
                                         for r in point_runs(p, as_factors(p, x), args.resolution, yield_strain=v, hardening=h)])
        for p in fitted:
            start_plastic = (YIELD_STRAIN.get(p), SKIN_HARDENING.get(p))
            plastic = [start_plastic]  # (ε, h) of each point of the history
            for _, x, v, h in cands[p]:
                history[p].append((x, measured_point(p, collect(cache, point_runs(p, as_factors(p, x), args.resolution,
                                                                                  yield_strain=v, hardening=h)))))
                plastic.append((start_plastic[0] if v is None else v, start_plastic[1] if h is None else h))
            candidates[p] = [c[0] for c in cands[p]]
            chosen = history[p].index(best_point(history[p]))
            start_name = "start (elastic)" if not start_plastic[0] else (
                f"start (yield {start_plastic[0]:g}" + (f", hardening {start_plastic[1]:g})" if start_plastic[1] else ")"))
            print(f"  IN-{p}: " + ", ".join(f"{n} {point_score(h)}" for n, h in zip([start_name] + candidates[p], history[p])), flush=True)
            eps, h = plastic[chosen]
            YIELD_STRAIN.pop(p, None)
            SKIN_HARDENING.pop(p, None)
            if eps:
                YIELD_STRAIN[p] = eps
                if h:
                    SKIN_HARDENING[p] = h
    local = {p: sens[section(p)] for p in fitted} if not no_fit else {}  # per internode, Broyden-updated
    for it in range(args.iterations + 1 if not no_fit else 0):
        print(f"4.{it} fit and realise", flush=True)
        new = {p: fit_internode(p, history[p][-1][1], history[p][-1][0], local[p]) for p in fitted}
        run_all(path, args.jobs, cache, [r for p in fitted for r in realise(p, new[p])])
        for p in fitted:
            history[p].append((new[p], measured_point(p, collect(cache, realise(p, new[p])))))
            local[p] = broyden(local[p], p, history[p][-2], history[p][-1])
        errs = [abs(s / m - 1) for p in fitted for (s, m) in history[p][-1][1].values()]
        print(f"  iteration {it}: {len(errs)} metrics, {sum(e <= 0.15 for e in errs)} within 15 %, "
              f"{sum(e <= 0.30 for e in errs)} within 30 %", flush=True)
    # The stored point of each internode: the realised iterate that `best_point` ranks first
    # (most metrics: a run that ends early drops a metric, which must not pass for a better
    # fit; then most within 30 %, 15 %, then the error sum); a start set is itself a
    # candidate, the reference set is not.
    first = 0 if args.start else 1
    best = {p: best_point(history[p][first:]) for p in fitted}
    factors = {p: dict(zip(groups(section(p)), best[p][0] if p in best else x_start[p])) for p in internodes}
    kept = (pathlib.Path(args.start).read_text(), [p for p in internodes if p not in fitted]) if args.start else None
    first_tag = "start" if args.start else "reference"
    # stored at the start set's own factors: its tables as they are (not re-derived at 6 digits)
    verbatim = [p for p in fitted if best[p][0] == x_set[p]] if args.start else []
    for p in fitted:
        k = next(i for i, h in enumerate(history[p]) if h is best[p])
        print(f"  IN-{p}: stored {point_names(len(history[p]), first_tag, p in own_first, candidates.get(p, ()))[k]} ({point_score(best[p])})", flush=True)
    write_set(factors, ec, ed, sens, history, command, best, first_tag, chain, kept, own_first, verbatim, candidates)
    return 0


if __name__ == "__main__":
    sys.exit(main())
