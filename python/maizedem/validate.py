"""Main job (virtual laboratory): every experiment for every internode at the default
resolution through the MaizeLab FMU (fmpy), features extracted from the simulated curves,
compared with the thesis's measurements (data/measurements.toml).

    python -m maizedem.validate [--out out/validation] [--set calibrated-coarse] [--jobs 2 | --scheduler ADDRESS]
                                [--resolution coarse] [--only SC,TB] [--internodes 1,4,10]
                                [--vtk out/vtk] [--seed 0]

Writes report.json ({metrics: [{experiment, internode, quantity, unit, measured, simulated,
rel_error, source, role, spread, quasi_static}], summary: {held_out: {n, within_15pct,
within_30pct}, fitted: {...}, n, within_15pct, within_30pct, seed_used_in_fit, cb_regime, ...},
quasi_static: [{spec, index, ok}]}), report.md (the held-out score first) and PNG plots.
A metric's role, "fitted" or "held_out", comes from the set file's `[fit] fitted_on`
(fit_declaration); a set without it is refused.
Feature extraction is post-processing of the recorded curves (preload point, value at
κ = 0.75, work by the trapezoid rule of Eq. 3.12, peak); no physics is computed here.
"""

import argparse
import json
import math
import pathlib
import sys
import time
import tomllib

import numpy as np

from . import fmu, measured, sweep

# The apparatus (data/apparatus.toml, 3.5): the preload (N) from which a test's displacement
# counts, the compression κ = s / d at which SC and LC end, TB's stroke (m) after the preload.
PRELOAD = {e: float(measured.APPARATUS[e]["preload_N"]) for e in ("SC", "LC", "TB", "CB")}
KAPPA_END = {e: float(measured.APPARATUS[e]["kappa_end"]) for e in ("SC", "LC")}
STROKE_TB_M = measured.APPARATUS["TB"]["stroke_mm"] / 1000.0
STROKE_CB_M = measured.APPARATUS["CB"]["stroke_mm"] / 1000.0


EXPERIMENTS = ("SC", "LC", "TB", "DC", "CB", "ED", "EC")
ROLES = ("held_out", "fitted")


class MissingFitDeclaration(ValueError):
    """A parameter set file without `[fit] fitted_on`: its metrics cannot be told fitted or
    held out, and a missing declaration must not pass calibration off as validation."""


def fit_declaration(set_name, path=None):
    """What parameter set `set_name` was fitted on, read from its file's `[fit]` table:
    `fitted_on` (experiments; required, [] for a set fitted on none), `fitted_internodes`
    (per experiment, where only some internodes were fitted; absent = every one), `seeds`
    (the seeds of the fit; default [0] for a set fitted on something, [] otherwise) and
    `fitted_on_source`. Raises MissingFitDeclaration naming the file and the key."""
    path = pathlib.Path(path) if path else measured.DATA / "parameters" / f"{set_name}.toml"
    with open(path, "rb") as f:
        fit = tomllib.load(f).get("fit", {})
    if "fitted_on" not in fit:
        raise MissingFitDeclaration(
            f"{path}: no `[fit] fitted_on` (the experiments this set was fitted on; [] for none), so its metrics "
            "cannot be told fitted or held out")
    exps = list(fit["fitted_on"])
    bad = [e for e in exps if e not in EXPERIMENTS]
    if bad or len(set(exps)) != len(exps):
        raise ValueError(f"{path}: [fit] fitted_on {exps}: each one of {', '.join(EXPERIMENTS)}, once")
    internodes = {e: sorted(int(p) for p in ps) for e, ps in fit.get("fitted_internodes", {}).items()}
    if set(internodes) - set(exps):
        raise ValueError(f"{path}: [fit] fitted_internodes names {sorted(set(internodes) - set(exps))}, not in fitted_on")
    seeds = sorted(int(k) for k in fit.get("seeds", [0] if exps else []))
    return {"file": str(path), "fitted_on": exps, "fitted_internodes": internodes, "seeds": seeds,
            "source": fit.get("fitted_on_source", "")}


def role_of(metric, decl):
    """"fitted" if the set was fitted on this metric's experiment (at its internode), else
    "held_out"."""
    e = metric["experiment"]
    if e not in decl["fitted_on"]:
        return "held_out"
    ps = decl["fitted_internodes"].get(e)
    return "held_out" if ps is not None and metric["internode"] not in ps else "fitted"


def fitted_seeds(set_name):
    """The seeds a parameter set's fit ran at (`[fit] seeds`; [0] by default for a set fitted
    on something; none for a set fitted on nothing)."""
    return set(fit_declaration(set_name)["seeds"])


# A run of a quasi-static test (3.5) is flagged when its kinetic energy exceeds this share of
# the tool's work (the `quasi_static_index` probe, KE / W) at the end of its feature window.
QUASI_STATIC_LIMIT = 0.05
QUASI_STATIC_EXPERIMENTS = ("SC", "LC", "TB", "CB")


def quasi_static(exp, p, run):
    """{index, ok, max_in_window, max_at_mm} of a run of a quasi-static test: `index` is the
    probe `quasi_static_index` (KE / tool work) at the end of the window its features read
    (SC, LC: κ = 0.75 after the preload; TB: the 30 mm stroke; interpolated in the tool's
    travel; CB: the larger of its values at the peak force and at the run's last sample, where
    F_max, DoP and φ are read: at the end alone the work the tool lost to breaking bonds and
    contact damping hides an impact, 0.029 at the default rate against 0.139 at its peak,
    docs/numerics.md), ok when it is at most QUASI_STATIC_LIMIT; `regime` "quasi-static" or
    "dynamic"; the largest value inside the window (from the preload) and where, for
    information. None for the other tests or a run without the probe."""
    c = run["curves"]
    q = c.get("quasi_static_index")
    if exp not in QUASI_STATIC_EXPERIMENTS or q is None or len(q) == 0:
        return None
    q = np.asarray(q, dtype=float)
    s0, m = after_preload(c["tool_displacement"], c["tool_force"], PRELOAD[exp])
    if s0 is None:
        return None
    ss, qq = s0[m], q[m]
    if exp == "CB":
        f = np.asarray(c["tool_force"], dtype=float)
        end, val = float(ss[-1]), max(float(q[-1]), float(q[int(np.argmax(f))]))
    else:
        end = KAPPA_END[exp] * measured.virtual_diameter_mm(p) * 1e-3 if exp in ("SC", "LC") else STROKE_TB_M
        val = float(np.interp(end, ss, qq)) if ss[-1] >= end else float(qq[-1])
    if not math.isfinite(val):
        return None
    # for information: the largest KE/W inside the window (early on, W is small and a break's
    # kinetic energy weighs more; the flag is the end value, as the features are read there)
    w = np.where((ss <= end) & np.isfinite(qq), qq, -np.inf)
    k = int(np.argmax(w))
    ok = bool(val <= QUASI_STATIC_LIMIT)
    return {"index": val, "ok": ok, "regime": "quasi-static" if ok else "dynamic",
            "max_in_window": float(w[k]) if math.isfinite(w[k]) else None, "max_at_mm": float(ss[k] * 1e3)}


def score(metrics):
    """{n, within_15pct, within_30pct} of a list of metrics."""
    return {"n": len(metrics), "within_15pct": sum(abs(m["rel_error"]) <= 0.15 for m in metrics),
            "within_30pct": sum(abs(m["rel_error"]) <= 0.30 for m in metrics)}


def split_score(metrics):
    """The combined score with the held-out and the fitted ones beside it."""
    return {**score(metrics), **{r: score([m for m in metrics if m["role"] == r]) for r in ROLES}}


def summarise(metrics, decl, seed):
    """report.json's `summary`: the held-out and the fitted score apart (the combined n,
    within_15pct, within_30pct kept for readers of the old report), whether the report's seed
    is one the set was fitted at, and how many metrics come from runs that were not
    quasi-static."""
    flagged = [m for m in metrics if m.get("quasi_static") and not m["quasi_static"]["ok"]]
    return {**split_score(metrics), "seed": seed, "fit_seeds": decl["seeds"], "seed_used_in_fit": seed in decl["seeds"],
            "fitted_on": decl["fitted_on"], "fitted_internodes": decl["fitted_internodes"],
            "fit_declaration": decl["file"], "fit_declaration_source": decl["source"],
            "not_quasi_static": len(flagged), "quasi_static_limit": QUASI_STATIC_LIMIT}


def run_specs(experiments, internodes, set_name, resolution, seed=0, cb_rate=None):
    """(experiment, internode, scenario) of every run. `seed` (packing and bond strengths;
    0, the default, is not written) goes into every scenario, so a report can be repeated
    over seeds to see how much of its score is the realisations the set was fitted on.
    `cb_rate` (None: the lab's default, an impact) is CB's loading-rate factor: a
    quasi-static CB needs ~10^5-10^6 steps (docs/numerics.md, "CB: what sets the time step
    and what a quasi-static run costs"), which the main job cannot afford."""
    if not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
    specs = []
    seed_q = f"&seed={seed}" if seed else ""
    base = f"set={set_name}&resolution={resolution}{seed_q}"
    for e in ("SC", "LC", "TB", "DC"):
        if e in experiments:
            specs += [(e, p, f"{e}?internode={p}&{base}") for p in internodes]
    if cb_rate is not None and not (cb_rate >= 1 and math.isfinite(cb_rate)):
        raise ValueError(f"cb_rate must be a loading-rate factor >= 1, not {cb_rate!r}")
    if "CB" in experiments:
        specs.append(("CB", 0, f"CB?{base}" + (f"&rate={cb_rate:g}" if cb_rate is not None else "")))
    if "ED" in experiments:
        specs.append(("ED", 0, f"ED?{base}"))
    if "EC" in experiments:
        for sheet in ("steel", "polyethylene"):
            for orient in ("axial", "radial"):
                specs.append(("EC", 0, f"EC?sheet={sheet}&orientation={orient}&set={set_name}{seed_q}"))
    return specs


# Longest runs first (TB ~50-400 s, CB ~200 s, DC and LC ~50-160 s, ED ~80 s, SC ~3-40 s, EC
# ~1 s at the coarse resolution), so that two workers do not end with one long run alone.
RUN_ORDER = ("TB", "CB", "DC", "LC", "ED", "SC", "EC")


# The lab's default of `set` per resolution (lab/src/experiment/mod.rs, default_set).
DEFAULT_SET = {"coarse": "calibrated-coarse", "thesis": "calibrated-thesis"}
SAMPLES = 400
VTK_FRAMES = 20


def vtk_stem(vtk_dir, spec):
    """File stem of a run's VTK frames: the scenario name with ?, &, = made file-safe."""
    return str(pathlib.Path(vtk_dir) / spec.replace("?", "_").replace("&", "_").replace("=", "-"))


def feature_end_m(spec):
    """Tool displacement after the preload (m) at which the features of `spec` end (SC, LC:
    κ = 0.75, KAPPA_END; TB: the 30 mm stroke, STROKE_TB_M), or None where they need the whole run."""
    exp = spec.split("?")[0]
    if exp in ("SC", "LC"):
        return KAPPA_END[exp] * measured.virtual_diameter_mm(int(spec.split("internode=")[1].split("&")[0])) * 1e-3
    return STROKE_TB_M if exp == "TB" else None


def stop_past(exp, end_m):
    """fmpy `step_finished` callback that ends a run at the first sample past `end_m` of
    tool displacement after the preload: the scenarios run a margin further (for a late
    preload), and nothing a feature reads lies beyond that sample, so the features are those
    of the whole run."""
    state = {}

    def step_finished(time, recorder):
        if "cols" not in state:
            names = [c[0] for c in recorder.cols]
            state["cols"] = (names.index("tool_displacement"), names.index("tool_force"))
        i_s, i_f = state["cols"]
        row = recorder.rows[-1]
        if "s0" not in state and row[i_f] >= PRELOAD[exp]:
            state["s0"] = row[i_s]
        return not ("s0" in state and row[i_s] - state["s0"] > end_m)

    return step_finished


def run_one(fmu_path, spec, overrides="", fraction=1.0, vtk_dir=None, early_stop=True, threads=1):
    """Simulate one experiment (with optional parameter `overrides`, "name=value;…", for
    `fraction` of its duration, writing VTK_FRAMES + 1 VTK frames into `vtk_dir` if given);
    returns its curves (numpy arrays) and metadata. `early_stop` ends SC, LC and TB runs
    one sample past the end of their features (`stop_past`). The run steps on `threads`
    threads (1: the workers already fill the cores; the results do not depend on it)."""
    t0 = time.time()
    start = {"overrides": overrides} if overrides else {}
    info = fmu.ScenarioInfo(fmu_path, spec, start)
    info.duration *= fraction
    if vtk_dir:  # only for the stepping instance (ScenarioInfo would write a frame 0 too)
        start = dict(start, vtk_path=vtk_stem(vtk_dir, spec), vtk_every=SAMPLES // VTK_FRAMES)
    probes = [f"probe_{k + 1}" for k in range(len(info.probe_names))]
    outputs = ["tool_displacement", "tool_force", "tool_work", "kinetic_energy", "broken_bonds"] + probes
    # VTK runs go to the end: the frames cover the whole scenario
    end_m = feature_end_m(spec) if early_stop and not vtk_dir else None
    stop = stop_past(spec.split("?")[0], end_m) if end_m is not None else None
    start = dict(start, threads=threads)
    res = fmu.simulate(fmu_path, spec, info.duration, samples=SAMPLES, outputs=outputs, start_values=start, step_finished=stop)
    curves = {"time": np.array(res["time"])}
    for o in outputs:
        name = info.probe_names[probes.index(o)] if o in probes else o
        curves[name] = np.array(res[o], dtype=float)
    return {"spec": spec, "duration": info.duration, "dt": info.dt, "curves": curves, "seconds": time.time() - t0}


def after_preload(s, f, preload):
    """Displacement shifted to the preload point (first force ≥ preload), and the mask."""
    idx = np.argmax(f >= preload) if np.any(f >= preload) else None
    if idx is None:
        return None, None
    return s - s[idx], np.arange(len(s)) >= idx


def value_at(s, f, x):
    return float(np.interp(x, s, f)) if s[-1] >= x else float("nan")


def work_to(s, f, x):
    """Work from the start of `s` to displacement x; NaN if the run ends before x (a
    truncated integral would pass for a low work)."""
    if s[-1] < x:
        return float("nan")
    m = s <= x
    return float(np.trapezoid(f[m], s[m])) if m.sum() > 1 else float("nan")


def features(exp, p, run):
    """Simulated metrics {(quantity, unit): value} of one run."""
    c = run["curves"]
    s, f = c["tool_displacement"], c["tool_force"]
    out = {}
    if exp in ("SC", "LC"):
        d = measured.virtual_diameter_mm(p) * 1e-3
        s0, m = after_preload(s, f, PRELOAD[exp])
        if s0 is not None:
            ss, ff = s0[m], f[m]
            out[("F_kappa_0.75" if exp == "SC" else "F_max", "N")] = value_at(ss, ff, KAPPA_END[exp] * d)
            out[("work", "J")] = work_to(ss, ff, KAPPA_END[exp] * d)
            if exp == "LC":
                band = (ss >= 0.30 * d) & (ss <= 0.45 * d)
                out[("F_constant", "N")] = float(ff[band].mean()) if band.any() else float("nan")
    elif exp == "TB":
        s0, m = after_preload(s, f, PRELOAD["TB"])
        if s0 is not None:
            ss, ff = s0[m], f[m]
            # the test's stroke counted from the preload; the run goes a margin past it
            # (lab tb.rs TB_END_MARGIN) and a late rise there is not part of the test
            inside = ss <= STROKE_TB_M
            k = int(np.argmax(np.where(inside, ff, -np.inf)))
            out[("F_max", "N")] = float(ff[k])
            out[("DoP", "mm")] = float(ss[k] * 1e3)  # displacement of the peak (Eq. 4.20), after the preload
            tail = inside & (ss >= 0.8 * min(STROKE_TB_M, ss[-1]))
            out[("F_ultimate", "N")] = float(ff[tail].mean())
            out[("work", "J")] = work_to(ss, ff, STROKE_TB_M)
    elif exp == "DC":
        out[("work", "J")] = float(c["tool_work"][-1])
    elif exp == "CB":
        k = int(np.argmax(f))
        out[("F_max", "N")] = float(f[k])
        out[("DoP", "mm")] = float(s[k] * 1e3)
        # 4.2.4's ultimate/peak ratio: the force at the end of the 200 mm stroke over the
        # peak (the curve "drops to about one-fifth", 4.3.2); NaN if the run ends short
        out[("phi_ultimate_over_peak", "1")] = float(f[-1] / f[k]) if s[-1] >= STROKE_CB_M * (1 - 1e-6) and f[k] > 0 else float("nan")
    elif exp == "ED":
        # the engine's running maximum, while the ear is attached, of the deck force as the
        # testing machine recorded it (means over its 100 Hz samples; ed.rs); after the
        # break the loose ear's impacts don't count
        out[("F_detach", "N")] = float(c["detachment_force"][-1])
    elif exp == "EC":
        spec = run["spec"]
        sheet = "steel" if "sheet=steel" in spec else "polyethylene"
        orient = "axial" if "orientation=axial" in spec else "radial"
        # the engine's running maximum of the centre of mass's rise over the first flight
        out[(f"bounce_{sheet}_{orient}", "mm")] = 1e3 * float(c["bounce_height"][-1])
    return out


def compare(e, p, run, table, decl=None):
    """Metrics of one run: its features next to the measured values of the same quantity,
    each with its `role` (fitted or held out by the set's declaration `decl`, see
    fit_declaration), the measured `spread` where one is given and the run's `quasi_static`
    {index, ok} (None for the dynamic tests)."""
    out = []
    qs = quasi_static(e, p, run)
    for (q, unit), sim in features(e, p, run).items():
        meas = table.get((e, q, unit), {}).get(p)
        if meas is None or sim is None or not math.isfinite(sim):
            continue
        v, src = meas
        out.append({"experiment": e, "internode": p, "quantity": q, "unit": unit, "measured": v,
                    "simulated": sim, "rel_error": (sim - v) / v, "source": src,
                    "spread": measured.spread(e, q, p), "quasi_static": qs})
        if decl is not None:
            out[-1]["role"] = role_of(out[-1], decl)
    return out


def plots(out, runs, table, metrics):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_exp = {}
    for (exp, p), run in runs.items():
        by_exp.setdefault(exp, []).append((p, run))
    for exp, items in by_exp.items():
        if exp == "EC":
            continue
        fig, ax = plt.subplots(figsize=(7, 4.2))
        cmap = plt.get_cmap("viridis")
        for p, run in sorted(items, key=lambda x: x[0]):
            c = run["curves"]
            ax.plot(c["tool_displacement"] * 1e3, c["tool_force"], color=cmap((p - 1) / 9 if p else 0.5), lw=1,
                    label=f"IN-{p}" if p else exp)
        for (e, q, unit), vals in table.items():
            if e != exp or unit != "N":
                continue
            for p, (v, _) in vals.items():
                if exp in ("SC", "LC") and q in ("F_kappa_0.75", "F_max"):
                    x = KAPPA_END[exp] * measured.virtual_diameter_mm(p)
                    ax.plot([x], [v], "kx")
                elif exp == "TB" and q == "F_max":
                    ax.plot([0], [v], "k_", ms=12)
                elif p == 0:
                    ax.axhline(v, color="k", ls="--", lw=0.8)
        ax.set_xlabel("tool displacement [mm]")
        ax.set_ylabel("tool force [N]")
        ax.set_title(f"{exp}: simulated curves; measured features in black")
        ax.legend(fontsize=6, ncol=2)
        fig.tight_layout()
        fig.savefig(out / f"{exp}_force_displacement.png", dpi=110)
        plt.close(fig)
    bars(out, metrics, plt)


HELD_OUT_HATCH = "//"


def bars(out, metrics, plt=None):
    """per_internode_bars.png: measured and simulated, one panel per per-internode quantity
    and one for the plant-level tests (simulated / measured, so their units share an axis);
    the measured spread as error bars where data/measurements.toml gives one
    (measured.spread), held-out simulated bars hatched, fitted ones plain."""
    if plt is None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    per_p, plant = {}, []
    for m in metrics:
        if m["internode"]:
            per_p.setdefault((m["experiment"], m["quantity"], m["unit"]), []).append(m)
        else:
            plant.append(m)
    keys = sorted(per_p)
    if not keys and not plant:
        return
    n_ax = len(keys) + bool(plant)
    fig, axes = plt.subplots(n_ax, 1, figsize=(7, 2.2 * n_ax + 0.4), squeeze=False)
    c_meas, c_sim = "tab:blue", "tab:orange"

    def draw(ax, xs, ms, meas, sim, err):
        ax.bar(xs - 0.2, meas, 0.4, color=c_meas, yerr=err, capsize=2, error_kw={"lw": 0.8})
        for x, m, v in zip(xs, ms, sim):
            held = m.get("role") == "held_out"
            ax.bar(x + 0.2, v, 0.4, color=c_sim, hatch=HELD_OUT_HATCH if held else None,
                   edgecolor="k" if held else c_sim, lw=0.5)

    def yerr(ms, scale=None):
        lo, hi = [], []
        for k, m in enumerate(ms):
            sp = m.get("spread")
            f = scale[k] if scale is not None else 1.0
            lo.append(max(0.0, (m["measured"] - sp["lo"]) * f) if sp else 0.0)
            hi.append(max(0.0, (sp["hi"] - m["measured"]) * f) if sp else 0.0)
        return np.array([lo, hi]) if any(m.get("spread") for m in ms) else None

    for ax, k in zip(axes[:, 0], keys):
        ms = sorted(per_p[k], key=lambda m: m["internode"])
        xs = np.array([m["internode"] for m in ms], dtype=float)
        draw(ax, xs, ms, [m["measured"] for m in ms], [m["simulated"] for m in ms], yerr(ms))
        ax.set_ylabel(f"{k[0]} {k[1]} [{k[2]}]", fontsize=7)
        ax.set_xticks(range(1, 11))
        ax.tick_params(labelsize=7)
    if plant:
        ax = axes[-1, 0]
        ms = sorted(plant, key=lambda m: (m["experiment"], m["quantity"]))
        xs = np.arange(len(ms), dtype=float)
        inv = [1.0 / m["measured"] for m in ms]
        draw(ax, xs, ms, [1.0] * len(ms), [m["simulated"] / m["measured"] for m in ms], yerr(ms, inv))
        ax.set_xticks(xs)
        ax.set_xticklabels([f"{m['experiment']} {m['quantity'].replace('bounce_', '')}" for m in ms], fontsize=6, rotation=20)
        ratios = [m["simulated"] / m["measured"] for m in ms]
        if max(ratios) > 5 or min(ratios) < 0.2:  # a miss by a factor (CB's impact) would flatten the rest
            ax.set_yscale("log")
            ax.axhline(1.0, color="k", lw=0.5)
        ax.set_ylabel("simulated / measured", fontsize=7)
        ax.tick_params(axis="y", labelsize=7)
    if keys:
        axes[len(keys) - 1, 0].set_xlabel("internode p", fontsize=8)
    handles = [Patch(color=c_meas, label="measured (error bar: CI95 or range where printed; none per internode)"),
               Patch(facecolor=c_sim, edgecolor=c_sim, label="simulated, fitted (calibration)"),
               Patch(facecolor=c_sim, edgecolor="k", hatch=HELD_OUT_HATCH, label="simulated, held out (validation)")]
    fig.legend(handles=handles, loc="upper center", ncol=3, fontsize=6, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.35 / (2.2 * n_ax + 0.4)))
    fig.savefig(out / "per_internode_bars.png", dpi=100)
    plt.close(fig)


def summary_by_group(metrics):
    """{group: {n, within_15pct, within_30pct, held_out: {...}, fitted: {...}}} for Section A
    (IN-1…5), Section B (IN-6…10), the plant-level tests (EC, ED, CB) and each experiment by
    section; the role split where the metrics carry a `role`."""
    def key_of(m):
        return "A" if 1 <= m["internode"] <= 5 else "B" if m["internode"] >= 6 else None
    groups = {}
    for m in metrics:
        sec = key_of(m)
        names = [f"Section {sec}", f"{m['experiment']} Section {sec}"] if sec else ["EC, ED, CB"]
        for g in names:
            groups.setdefault(g, []).append(m)
    order = ["Section A", "Section B", "EC, ED, CB"]
    split = all("role" in m for m in metrics)
    return {g: (split_score if split else score)(groups[g]) for g in order + sorted(set(groups) - set(order)) if g in groups}


def curve_shape(metrics):
    """Shape indicators per internode, measured and simulated, from the metrics (ratios of
    features, so the level of the curve drops out): SC fullness W / (F(κ = 0.75) · 0.75 d)
    (d = Table 5.1 d_IN; 1/2 for a linear rise, small for a curve that carries little until it
    stiffens late) and LC F_constant / F_max (how much the section carries after the skin
    breaks). A shape error no scale factor can fix points at a missing effect (SPEC §8)."""
    by = {(m["experiment"], m["internode"], m["quantity"]): m for m in metrics}
    rows = []
    for p in range(1, 11):
        row = {"internode": p}
        sc = [by.get(("SC", p, q)) for q in ("work", "F_kappa_0.75")]
        if all(sc):
            scale = KAPPA_END["SC"] * measured.virtual_diameter_mm(p) * 1e-3
            row["SC_fullness"] = [sc[0][k] / (sc[1][k] * scale) for k in ("measured", "simulated")]
        lc = [by.get(("LC", p, q)) for q in ("F_constant", "F_max")]
        if all(lc):
            row["LC_constant_over_max"] = [lc[0][k] / lc[1][k] for k in ("measured", "simulated")]
        if len(row) > 1:
            rows.append(row)
    return rows


def hardening_words(h):
    """How a hinge's plastic modulus h (H / E_B) reads in the set and the report."""
    return f"{'softening' if h < 0 else 'hardening'} {h:g} x E_B" if h else "no hardening"


def model_effects(set_name):
    """Effects beyond the thesis's model that parameter set `set_name` switches on (its
    `[model]` table, and an elastic–plastic longitudinal skin where `[fit.IN-p]` has a
    `skin_yield_strain`)."""
    path = measured.DATA / "parameters" / f"{set_name}.toml"
    with open(path, "rb") as f:
        t = tomllib.load(f)
    out = [{"section_b_pith": "Section B pith (data/plant.toml [structure.section_B_pith])",
            "ear_body_restitution": "the ear's restitution as one body (EC, ED; core ClumpRestitution::Body)",
            "mesh_contacts_per_triangle": "mesh contacts counted per triangle, as the set was fitted (not a plant effect: "
                                          "the engine before 2026-12-19, docs/scenarios.md)"}.get(k, k)
           for k, v in t.get("model", {}).items() if v is True]
    fits = {p: f for p in range(1, 11) if "skin_yield_strain" in (f := t.get("fit", {}).get(f"IN-{p}", {}))}
    if fits:
        out.append("elastic–plastic longitudinal skin, the plastic hinge (yield strain " + ", ".join(
            f"IN-{p} {f['skin_yield_strain']:g}" + (f" {hardening_words(f['skin_hardening'])}" if f.get("skin_hardening") else "")
            for p, f in fits.items()) + "; calibrate --skin-yield-strains, --try)")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(fmu.REPO / "out" / "validation"))
    ap.add_argument("--fmu", default=None)
    ap.add_argument("--set", default=None, help="parameter set (default: the one calibrated for the resolution, "
                    "calibrated-coarse or calibrated-thesis)")
    ap.add_argument("--resolution", default="coarse")
    sweep.add_arguments(ap)
    ap.add_argument("--only", default="SC,LC,TB,CB,DC,ED,EC")
    ap.add_argument("--internodes", default="1,2,3,4,5,6,7,8,9,10")
    ap.add_argument("--seed", type=int, default=0, help="seed of the core packing and the drawn bond strengths in every run "
                    "(0, the default; a fitted set's [fit] seeds lists the seeds it was fitted at)")
    ap.add_argument("--cb-rate", type=float, default=None, metavar="R", help="CB's loading-rate factor (default: the lab's, "
                    "14400, an impact); a quasi-static CB needs R <~ 200-800 and hours (docs/numerics.md)")
    ap.add_argument("--vtk", default=None, metavar="DIR", help=f"also write {VTK_FRAMES + 1} VTK frames of every run into DIR (ParaView)")
    args = ap.parse_args(argv)
    args.set = args.set or DEFAULT_SET[args.resolution]
    experiments = args.only.split(",")
    internodes = [int(x) for x in args.internodes.split(",")]
    try:
        specs = run_specs(experiments, internodes, args.set, args.resolution, args.seed, args.cb_rate)
        decl = fit_declaration(args.set)  # before any run: a set without it is refused
    except ValueError as err:
        ap.error(str(err))
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = pathlib.Path(args.fmu) if args.fmu else fmu.build()
    workers = sweep.workers_of(args)
    print(f"FMU {path}; {len(specs)} runs on {workers.describe()}", flush=True)
    t0 = time.time()
    runs, failures = {}, []
    # default arguments of run_one up to vtk_dir, given by position (sweep tasks are positional)
    tasks = {(e, p, spec): (str(path), spec, "", 1.0, args.vtk)
             for e, p, spec in sorted(specs, key=lambda s: RUN_ORDER.index(s[0]))}
    for k, ((e, p, spec), r, ex) in enumerate(sweep.run(run_one, tasks, workers), 1):
        if ex is not None:  # keep going: report what failed
            failures.append({"spec": spec, "error": str(ex)})
            print(f"[{k}/{len(specs)}] {spec}: FAILED {ex}", flush=True)
            continue
        key = (e, p) if e != "EC" else (e, spec)
        runs[key] = r
        qs = r["curves"].get("quasi_static_index")
        qs_txt = f", max KE/W {np.nanmax(qs[len(qs) // 10:]):.2e}" if qs is not None and len(qs) > 10 else ""
        print(f"[{k}/{len(specs)} {time.time() - t0:6.0f} s] {spec}: {r['seconds']:.1f} s{qs_txt}", flush=True)
    table = measured.metrics_table()
    metrics = []
    for key, run in runs.items():
        e = key[0]
        metrics += compare(e, key[1] if e != "EC" else 0, run, table, decl)
    metrics.sort(key=lambda m: (m["experiment"], m["quantity"], m["internode"]))
    n = len(metrics)
    summary = summarise(metrics, decl, args.seed)
    summary["cb_regime"] = cb_regime(runs)
    by_group = summary_by_group(metrics)
    shape = curve_shape(metrics)
    effects = model_effects(args.set)
    qs_runs = [{"spec": r["spec"], **q} for k, r in runs.items() if (q := quasi_static(k[0], k[1] if k[0] != "EC" else 0, r))]
    report = {"options": {"set": args.set, "resolution": args.resolution, "seed": args.seed, "fmu": str(path)},
              "model_effects": effects, "metrics": metrics, "summary": summary, "summary_by_group": by_group, "curve_shape": shape, "failures": failures,
              "quasi_static": qs_runs,
              "runs": [{"spec": r["spec"], "seconds": round(r["seconds"], 1), "dt": r["dt"], "duration": r["duration"]}
                       for r in runs.values()],
              "wall_seconds": round(time.time() - t0, 1)}
    (out / "report.json").write_text(json.dumps(report, indent=1))
    runs_by_key = {(k[0], k[1] if k[0] != "EC" else 0): v for k, v in runs.items()}
    plots(out, {k: v for k, v in runs_by_key.items() if k[0] != "EC"}, table, metrics)
    (out / "report.md").write_text("\n".join(report_head(args, summary, by_group, effects, report["wall_seconds"])
                                               + metric_table(metrics) + report_tail(report, shape, failures)) + "\n")
    ho = summary["held_out"]
    print(f"held out: {ho['n']} metrics, {ho['within_15pct']} within 15 %, {ho['within_30pct']} within 30 %; "
          f"fitted: {summary['fitted']['n']}, {summary['fitted']['within_15pct']}, {summary['fitted']['within_30pct']}; "
          f"report {out / 'report.md'}")
    return 0 if not failures else 1


def cb_regime(runs):
    """{spec, speed_m_per_s, index, regime} of the CB run (None without one): whether CB ran
    as the thesis's quasi-static bend or as an impact (its KE/W, the larger of the values at
    the peak force and at the end of the stroke, above QUASI_STATIC_LIMIT: `quasi_static`);
    the tool speed is the stroke over the run's duration."""
    r = runs.get(("CB", 0))
    q = quasi_static("CB", 0, r) if r else None
    if not q:
        return None
    return {"spec": r["spec"], "speed_m_per_s": STROKE_CB_M / r["duration"], "index": q["index"],
            "regime": "quasi-static bend" if q["ok"] else "impact"}


def cb_regime_words(c):
    """report.md's sentence on what CB was."""
    if c["regime"] == "quasi-static bend":
        return (f"CB ran as a quasi-static bend: tool {c['speed_m_per_s']:.3g} m/s, KE/W {c['index']:.3g} at the peak force "
                f"and the end of the stroke, the larger (≤ {QUASI_STATIC_LIMIT:g}).")
    return (f"**CB ran as an impact, not the thesis's quasi-static bend**: tool {c['speed_m_per_s']:.3g} m/s, KE/W "
            f"{c['index']:.3g} at the peak force or the end of the stroke, the larger (> {QUASI_STATIC_LIMIT:g}), so its held-out F_max, DoP and φ are those "
            "of an impact. A quasi-static CB (`--cb-rate`) needs ~10^5–10^6 steps, hours on one core (docs/numerics.md, "
            "\"CB: what sets the time step and what a quasi-static run costs\").")


def score_words(sc):
    return f"{sc['n']} metrics, {sc['within_15pct']} within 15 %, {sc['within_30pct']} within 30 %"


def report_head(args, summary, by_group, effects, wall):
    """report.md down to the group table: the held-out score first, then the fitted one, each
    labelled; the seed; the runs that were not quasi-static."""
    seed_txt = f", seed {args.seed}" if args.seed else ""
    fitted_on = ", ".join(e + (f" (IN-{', IN-'.join(map(str, summary['fitted_internodes'][e]))})" if e in summary["fitted_internodes"] else "")
                          for e in summary["fitted_on"]) or "nothing"
    seeds = summary["fit_seeds"]
    lines = [f"# Virtual laboratory vs measurements ({args.resolution} resolution, parameter set `{args.set}`{seed_txt})", "",
             f"**Held out (validation): {score_words(summary['held_out'])}**: the measurements this set was not fitted on.", "",
             f"**Fitted (calibration, in-sample): {score_words(summary['fitted'])}**: the set was fitted to these "
             "measurements, so this says how well the fit reaches them, not how well the model predicts.", "",
             f"All: {score_words(summary)} (30 % is the thesis's acceptance criterion); wall time {wall} s.", "",
             f"Fitted on: {fitted_on} (`[fit] fitted_on` in `{pathlib.Path(summary['fit_declaration']).name}`"
             + (f"; {summary['fit_declaration_source']}" if summary["fit_declaration_source"] else "") + ").", "",
             "Effects beyond the thesis's model in this set: " + (", ".join(effects) if effects else "none") + ".", "",
             f"Seed {args.seed} of the core packing and the bond strengths"
             + (f": **a seed the set was fitted at** (seeds {', '.join(map(str, seeds))}), so the fitted score is in-sample in the "
                "realisation too" if summary["seed_used_in_fit"] else (f", not one the set was fitted at (seeds {', '.join(map(str, seeds))})" if seeds else ""))
             + ". One sample of a stochastic model, where each measured value is a mean over 10–20 samples or a fit through them (3.5); "
             "`--seed K` runs another, `python -m maizedem.seed_spread DIR...` compares them (docs/calibration.md).", ""]
    if summary["not_quasi_static"]:
        lines += [f"Not quasi-static: {summary['not_quasi_static']} metrics come from runs of a quasi-static test whose kinetic energy "
                  f"exceeds {summary['quasi_static_limit']:g} of the tool's work at the end of the feature window (KE/W, marked "
                  "⚠ in the table): their forces carry inertia the test did not have.", ""]
    if summary.get("cb_regime"):
        lines += [cb_regime_words(summary["cb_regime"]), ""]
    lines += ["| group | n | within 15 % | within 30 % | held out: n, 15 %, 30 % | fitted: n, 15 %, 30 % |", "|---|---|---|---|---|---|"]
    trip = lambda v: f"{v['n']}, {v['within_15pct']}, {v['within_30pct']}"  # noqa: E731
    lines += [f"| {g} | {v['n']} | {v['within_15pct']} | {v['within_30pct']} | {trip(v['held_out'])} | {trip(v['fitted'])} |"
              for g, v in by_group.items()]
    return lines


def qs_cell(q):
    if not q:
        return "-"
    return f"{q['index']:.3f}" + ("" if q["ok"] else " ⚠")


def metric_table(metrics):
    lines = ["", "| experiment | internode | quantity | measured | simulated | rel. error | role | KE/W | source |",
             "|---|---|---|---|---|---|---|---|---|"]
    for m in metrics:
        role = m.get("role", "-").replace("_", " ")
        lines.append(f"| {m['experiment']} | {m['internode'] or '-'} | {m['quantity']} [{m['unit']}] | {m['measured']:.4g} | "
                     f"{m['simulated']:.4g} | {100 * m['rel_error']:+.1f} % | {role} | {qs_cell(m.get('quasi_static'))} | {m['source']} |")
    return lines


def report_tail(report, shape, failures):
    lines = []
    lines += ["", "## Curve shape (measured / simulated)", "",
              "SC fullness W / (F(κ = 0.75) · 0.75 d) and LC F_constant / F_max: ratios of features, so a scale "
              "factor cannot change them; a shape error points at a missing effect.", "",
              "| internode | SC fullness | LC F_constant / F_max |", "|---|---|---|"]
    fmt2 = lambda v: f"{v[0]:.3f} / {v[1]:.3f}" if v else "-"  # noqa: E731
    lines += [f"| IN-{r['internode']} | {fmt2(r.get('SC_fullness'))} | {fmt2(r.get('LC_constant_over_max'))} |" for r in shape]
    if failures:
        lines += ["", "## Runs that failed", ""] + [f"- `{f['spec']}`: {f['error']}" for f in failures]
    if report.get("quasi_static"):
        lines += ["", f"## Quasi-static index KE/W (flagged above {QUASI_STATIC_LIMIT:g} at the end of the feature window)", "",
                  "| scenario | KE/W at the end | quasi-static | largest in the window | at [mm after the preload] |", "|---|---|---|---|---|"]
        lines += [f"| `{q['spec']}` | {q['index']:.3g} | {'yes' if q['ok'] else '**no** ⚠'} | "
                  f"{q['max_in_window']:.3g} | {q['max_at_mm']:.2f} |" if q.get("max_in_window") is not None else
                  f"| `{q['spec']}` | {q['index']:.3g} | {'yes' if q['ok'] else '**no** ⚠'} | - | - |" for q in report["quasi_static"]]
    lines += ["", "## Runs", "", "| scenario | dt [s] | simulated time [s] | wall [s] |", "|---|---|---|---|"]
    lines += [f"| `{r['spec']}` | {r['dt']:.3g} | {r['duration']:.4g} | {r['seconds']} |" for r in report["runs"]]
    lines += ["", "Plots: `*_force_displacement.png`, `per_internode_bars.png`."]
    return lines


if __name__ == "__main__":
    sys.exit(main())
