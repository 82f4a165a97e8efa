"""python -m maizedem.discrepancy COMMAND --data DATASET --set SET [options]

    run         locate, signatures, name, report (all of it)
    locate      the base model's runs and the gap table / heat map
    signatures  the effect signatures (real runs on Dask) only
    name        rank the candidates on the cached signatures
    blind-generate / blind-score   the blind test (blind.py)

Results in out/discrepancy/ (report.md, report.json, gap.*, plots, runs.json cache)."""

import argparse
import json
import math
import pathlib
import sys
import time

from .. import fmu, sweep
from . import dataset as dsmod
from . import locate as loc
from . import name as nm
from . import registry as regmod
from . import runs as rmod
from . import signatures as sg


def common(ap):
    ap.add_argument("--data", required=True, help="dataset file (docs/discrepancy.md), or data/measurements.toml")
    ap.add_argument("--set", required=True, help="parameter set of the base model (e.g. calibrated-coarse)")
    ap.add_argument("--resolution", default="coarse")
    ap.add_argument("--seed", type=int, default=0, help="seed of the workflow's runs (base and signatures)")
    ap.add_argument("--base-off", default="", help="effects of SET switched off in the base model (comma list of registry names)")
    ap.add_argument("--candidates", default=None, help="only these candidates (comma list; default: the whole registry)")
    ap.add_argument("--registry", default=str(regmod.REGISTRY))
    ap.add_argument("--out", default=str(fmu.REPO / "out" / "discrepancy"))
    ap.add_argument("--fmu", default=None, help="MaizeLab.fmu (default: build it)")
    ap.add_argument("--model-noise", type=float, default=0.05,
                    help="assumed seed scatter of the model, as a fraction of its value (default 0.05)")
    ap.add_argument("--no-rerun", action="store_true", help="run: skip the real reruns of the fitted models (step 5)")
    sweep.add_arguments(ap)


class Context:
    def __init__(self, args):
        self.args = args
        self.ds = dsmod.load(args.data)
        self.reg = regmod.load(args.registry)
        self.base_off = tuple(x for x in args.base_off.split(",") if x)
        for b in self.base_off:
            self.reg.effect(b)
        self.candidates = args.candidates.split(",") if args.candidates else None
        self.out = pathlib.Path(args.out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.fmu = pathlib.Path(args.fmu) if args.fmu else fmu.build()
        self.cache = rmod.Cache(self.out / "runs.json", rmod.fmu_tag(self.fmu))
        self.workers = sweep.workers_of(args)
        self.plan = sg.plan(self.ds, self.reg, args.set, args.resolution, self.base_off, args.seed, self.candidates)
        n_fit, n_ho = len(self.ds.by_role("fitted")), len(self.ds.by_role("held_out"))
        print(f"dataset {self.ds.name} ({args.data}): {n_fit} fitted, {n_ho} held-out experiments, "
              f"{sum(len(e.features) for e in self.ds.experiments)} features; set {args.set}, base off: "
              f"{', '.join(self.base_off) or 'nothing'}; FMU {self.fmu}", flush=True)

    def provenance(self):
        return {"command": " ".join(["python -m maizedem.discrepancy"] + sys.argv[1:]), "dataset": self.args.data,
                "set": self.args.set, "resolution": self.args.resolution, "seed": self.args.seed, "base_off": list(self.base_off),
                "fmu_sha256": self.cache.tag, "registry": self.args.registry}

    def base_values(self):
        out = {}
        for e in self.ds.experiments:
            r = self.cache.get(regmod.key_of(*self.plan[(e.id, ("base",))]))
            out[e.id] = rmod.feature_vector(r, e) if r else [None] * len(e.features)
        return out


def do_locate(ctx):
    todo = [v for (eid, label), v in ctx.plan.items() if label == ("base",)]
    fails = rmod.run_all(ctx.fmu, ctx.cache, todo, ctx.workers, "locate (base model)")
    rows = loc.table(ctx.ds, ctx.base_values())
    loc.write(ctx.out, rows, {"provenance": ctx.provenance(), "failures": fails})
    worst = sorted((r for r in rows if r["z"] is not None), key=lambda r: -abs(r["z"]))[:5]
    print("locate: largest gaps " + "; ".join(f"{r['experiment']} {r['feature']} ({r['phase']}) z {r['z']:+.2f}" for r in worst), flush=True)
    return rows


def do_signatures(ctx):
    t0 = time.time()
    fails = rmod.run_all(ctx.fmu, ctx.cache, list(ctx.plan.values()), ctx.workers, "signatures")
    if fails:
        raise SystemExit(f"{len(fails)} signature runs failed (above); the cache keeps the others")
    sig = sg.build(ctx.ds, ctx.reg, ctx.plan, ctx.cache)
    sg.save(ctx.out / "signatures.json", sig, ctx.plan, ctx.cache, ctx.provenance())
    print(f"signatures: {len(ctx.plan)} runs ({time.time() - t0:.0f} s now), {ctx.out / 'signatures.json'}", flush=True)
    return sig


def report_name(ctx, sig, rows_base):
    res = nm.rank(ctx.reg, sig, ctx.ds, ctx.args.model_noise, ctx.candidates)
    ho = nm.rows(ctx.ds, sig, "held_out")
    fitted = nm.rows(ctx.ds, sig, "fitted")
    base_y = [sig[e.id]["y0"][i] for e, i, _ in ho]
    fits = {r["candidate"]: r for r in res["fits"]}
    gaps = {"base (set as is, no refit)": nm.gap(ho, base_y)}
    gaps["none (base factors refitted)"] = nm.gap(ho, nm.predict(ctx.reg, sig, fits["none"], ho))
    if res["named"] != "none":
        gaps[f"named: {res['named']}"] = nm.gap(ho, nm.predict(ctx.reg, sig, fits[res["named"]], ho))
    ctrl = nm.control_of(ctx.reg, res)
    if ctrl:
        gaps[f"control (wrong effect, same parameters): {ctrl['candidate']}"] = nm.gap(ho, nm.predict(ctx.reg, sig, ctrl, ho))
    best_other = next((r for r in res["fits"] if r["candidate"] != "none"), None)
    if best_other and res["named"] == "none":
        gaps[f"best candidate (not named): {best_other['candidate']}"] = nm.gap(ho, nm.predict(ctx.reg, sig, best_other, ho))
    fit_gaps = {"base": nm.gap(fitted, [sig[e.id]["y0"][i] for e, i, _ in fitted])}
    for c in ("none", res["named"]):
        fit_gaps[c] = nm.gap(fitted, nm.predict(ctx.reg, sig, fits[c], fitted))
    report = {"provenance": ctx.provenance(), "named": res["named"], "control": ctrl["candidate"] if ctrl else None, "threshold_delta_bic": res["threshold"],
              "delta_bic_none_minus_best": res["delta_bic_none_minus_best"], "n_fitted_features": res["n"],
              "n_held_out_features": len(ho), "model_noise": res["model_noise"], "left_out": res["left_out"],
              "fits": res["fits"], "held_out_gap_rms_z": gaps, "fitted_gap_rms_z": fit_gaps,
              "gap_surrogate_note": "gaps after a fit are the linear surrogate's predictions (signatures.py), not reruns",
              "locate": {"rows": rows_base, "cells": [{"experiment": k[0], "phase": k[1], **v} for k, v in loc.cells(rows_base).items()]}}
    (ctx.out / "report.json").write_text(json.dumps(report, indent=1))
    md = [f"# Discrepancy workflow: {ctx.ds.name}", "", f"Command: `{report['provenance']['command']}`", "",
          f"Base model: set `{ctx.args.set}`, {ctx.args.resolution} resolution, seed {ctx.args.seed}, effects switched off: "
          f"{', '.join(ctx.base_off) or 'none'}.", "",
          f"**Named: {res['named']}** (ΔBIC none − best candidate = {res['delta_bic_none_minus_best']:.1f}; a candidate is named "
          f"when ≥ {res['threshold']:g}, strong evidence).", "",
          f"{res['n']} fitted features; σ² = spread²/n + ({res['model_noise']:g} × model)² (model seed scatter assumed).", "",
          "| rank | candidate | k | χ² | BIC | AIC | ΔBIC | weight | evidence against | fitted parameters |", "|---|---|---|---|---|---|---|---|---|---|"]
    for i, r in enumerate(res["fits"], 1):
        ps = ", ".join(f"{k} {v:.3g}" for k, v in r["params"].items())
        md.append(f"| {i} | {r['candidate']} | {r['k']} | {r['chi2']:.1f} | {r['bic']:.1f} | {r['aic']:.1f} | {r['delta_bic']:.1f} | "
                  f"{r['weight']:.3f} | {r['evidence_against']} | {ps} |")
    md += ["", "Held-out gap (RMS z over the held-out features; after a fit: surrogate prediction):", "",
           "| model | RMS z |", "|---|---|"] + [f"| {k} | {v:.2f} |" for k, v in gaps.items()]
    md += ["", "Fitted gap (RMS z over the fitted features):", "", "| model | RMS z |", "|---|---|"]
    md += [f"| {k} | {v:.2f} |" for k, v in fit_gaps.items()]
    if res["left_out"]:
        md += ["", f"Left out (apply to no fitted feature): {', '.join(res['left_out'])}."]
    md += [""] + loc.markdown(rows_base, "Gap of the base model (locate)") + ["", "![gap heat map](gap_heatmap.png)"]
    (ctx.out / "report.md").write_text("\n".join(md) + "\n")
    print(f"name: {res['named']} (ΔBIC none − best {res['delta_bic_none_minus_best']:.1f}); ranking "
          + ", ".join(f"{r['candidate']} {r['delta_bic']:.1f}" for r in res["fits"]), flush=True)
    print("held-out gap RMS z: " + "; ".join(f"{k} {v:.2f}" for k, v in gaps.items()), flush=True)
    print(f"report {ctx.out / 'report.md'}", flush=True)
    return report


def point_of(ctx, fitres):
    """The model point of a fit: its effect, parameters and base factors, at the workflow's seed."""
    c = fitres["candidate"]
    facs = tuple((f.name, fitres["params"][f.name]) for f in ctx.reg.base_factors)
    prm = tuple((p.name, fitres["params"][f"{c}.{p.name}"]) for p in ctx.reg.effect(c).parameters)
    return regmod.Point(effect=c, params=prm, factors=facs, seed=ctx.args.seed)


def do_rerun(ctx, report):
    """Step 5: run the named model (and the control, and none refitted) for real on every
    experiment; the real held-out gap before and after, per feature and per experiment."""
    fits = {r["candidate"]: r for r in report["fits"]}
    # the base as run is "before"; none refitted is left out for cost (its surrogate gap is in the report)
    models = {} if report["named"] != "none" else {"none (base factors refitted)": fits["none"]}
    if report["named"] != "none":
        models[f"named: {report['named']}"] = fits[report["named"]]
    ctrl = report.get("control")
    if ctrl:
        models[f"control: {ctrl}"] = fits[ctrl]
    todo, keys = [], {}
    for label, fr in models.items():
        pt = point_of(ctx, fr)
        for e in ctx.ds.experiments:
            so = regmod.realise(ctx.reg, pt, e, ctx.args.set, ctx.args.resolution, ctx.base_off)
            keys[(label, e.id)] = so
            todo.append(so)
    fails = rmod.run_all(ctx.fmu, ctx.cache, todo, ctx.workers, "rerun (fitted models, real runs)")
    base = loc.table(ctx.ds, ctx.base_values())
    out = {"base (set as is, no refit)": base}
    for label in models:
        vals = {}
        for e in ctx.ds.experiments:
            r = ctx.cache.get(regmod.key_of(*keys[(label, e.id)]))
            vals[e.id] = rmod.feature_vector(r, e) if r else [None] * len(e.features)
        out[label] = loc.table(ctx.ds, vals)

    def rms(rows, role, exp=None):
        z = [r["z"] for r in rows if r["role"] == role and r["z"] is not None and (exp is None or r["experiment"] == exp)]
        return math.sqrt(sum(x * x for x in z) / len(z)) if z else float("nan")

    summary = {label: {"held_out": rms(rows, "held_out"), "fitted": rms(rows, "fitted"),
                       "per_experiment": {e.id: rms(rows, e.role, e.id) for e in ctx.ds.experiments}} for label, rows in out.items()}
    per_feature = [{"experiment": r0["experiment"], "role": r0["role"], "feature": r0["feature"], "measured": r0["measured"],
                    **{label: out[label][k]["z"] for label in out}} for k, r0 in enumerate(base)]
    return {"models": {k: {"candidate": v["candidate"], "params": v["params"]} for k, v in models.items()}, "gap_rms_z": summary,
            "per_feature_z": per_feature, "failures": fails}


def rerun_markdown(rr):
    labels = list(rr["gap_rms_z"])
    lines = ["", "## Real reruns of the fitted models (step 5)", "",
             "Every experiment rerun for real at the fitted point (the workflow's seed); RMS z.", "",
             "| model | held out | fitted |", "|---|---|---|"]
    lines += [f"| {k} | {v['held_out']:.2f} | {v['fitted']:.2f} |" for k, v in rr["gap_rms_z"].items()]
    lines += ["", "Per experiment (RMS z):", "", "| experiment | " + " | ".join(labels) + " |", "|---|" + "---|" * len(labels)]
    exps = list(rr["gap_rms_z"][labels[0]]["per_experiment"])
    lines += [f"| {e} | " + " | ".join(f"{rr['gap_rms_z'][k]['per_experiment'][e]:.2f}" for k in labels) + " |" for e in exps]
    lines += ["", "Per feature (z):", "", "| experiment | role | feature | " + " | ".join(labels) + " |",
              "|---|---|---|" + "---|" * len(labels)]
    for r in rr["per_feature_z"]:
        lines.append(f"| {r['experiment']} | {r['role'].replace('_', ' ')} | {r['feature']} | "
                     + " | ".join(f"{r[k]:+.2f}" if r[k] is not None else "-" for k in labels) + " |")
    return lines


def plot_gaps(ctx, rr):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    labels = list(rr["gap_rms_z"])
    exps = [e.id for e in ctx.ds.experiments]
    fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(exps)), 3.8))
    w = 0.8 / len(labels)
    for k, lab in enumerate(labels):
        v = [rr["gap_rms_z"][lab]["per_experiment"][e] for e in exps]
        ax.bar(np.arange(len(exps)) + k * w, v, w, label=lab)
    ax.set_xticks(np.arange(len(exps)) + 0.4 - w / 2, [e + ("\n(held out)" if ctx.ds.experiments[i].role == "held_out" else "")
                                                      for i, e in enumerate(exps)], fontsize=7)
    ax.set_ylabel("RMS z (specimen sd)")
    ax.set_title("Gap per experiment, real runs: before and after", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(ctx.out / "gap_before_after.png", dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m maizedem.discrepancy", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    for c in ("run", "locate", "signatures", "name"):
        common(sub.add_parser(c))
    from . import blind
    blind.add_commands(sub)
    args = ap.parse_args(argv)
    if args.cmd.startswith("blind"):
        return blind.main(args)
    ctx = Context(args)
    if args.cmd == "locate":
        do_locate(ctx)
        return 0
    if args.cmd in ("run", "signatures"):
        rows = do_locate(ctx)
        sig = do_signatures(ctx)
        if args.cmd == "signatures":
            return 0
    else:
        rows = loc.table(ctx.ds, ctx.base_values())
        sig = sg.build(ctx.ds, ctx.reg, ctx.plan, ctx.cache)
    report = report_name(ctx, sig, rows)
    if args.cmd == "run" and not args.no_rerun:
        rr = do_rerun(ctx, report)
        report["rerun"] = rr
        (ctx.out / "report.json").write_text(json.dumps(report, indent=1))
        with open(ctx.out / "report.md", "a") as fh:
            fh.write("\n".join(rerun_markdown(rr)) + "\n\n![gap before and after](gap_before_after.png)\n")
        plot_gaps(ctx, rr)
        print("rerun, real held-out gap RMS z: " + "; ".join(f"{k} {v['held_out']:.2f}" for k, v in rr["gap_rms_z"].items()), flush=True)
    return 0
