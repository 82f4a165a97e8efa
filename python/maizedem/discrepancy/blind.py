"""The blind test of the discrepancy workflow (SPEC §8, docs/discrepancy.md).

`blind-generate` draws, per case, a hidden model: an effect of the registry or "none"
(cycled, so each appears equally often), its parameters (uniform in θ over the middle 80 %
of each prior), base-factor shifts (each k log-uniform in [0.85, 1.18]: the data are never
exactly the base), a noise level (1, 3 or 10 %), a number of specimens and, for each
specimen, a seed of its own (BLIND_SEED0 + ...: never a seed the workflow fits, which runs
at --seed, 0 by default). Every specimen is a real run (the bank: bank.json of the blind
directory, reused by later generations). Its template features get multiplicative noise
v (1 + level N(0, 1)); its force–displacement curve (SC, LC, TB, CB) is written as a CSV
with additive noise of level × its peak force per sample, from which the reader derives the
phase features. It writes case-K/dataset.toml (the template's roles), case-K/curves/ and,
apart, case-K/answer.json (sealed: the hidden model).

`blind-score` names every case from its dataset alone (name.rank on the workflow's cached
signatures of the template's experiments) and reads the answers only then: confusion
matrix, top-1 accuracy, false discoveries on "none", held-out gap reduction (surrogate)
when the right effect is named, and parameter recovery (|fitted − hidden| / hidden)."""

import json
import math
import pathlib
import random

import numpy as np

from .. import fmu, sweep
from . import dataset as dsmod
from . import name as nm
from . import registry as regmod
from . import runs as rmod
from . import signatures as sg

BLIND_SEED0 = 1000
NOISE_LEVELS = (0.01, 0.03, 0.10)
FACTOR_RANGE = (0.85, 1.18)


def add_commands(sub):
    for c in ("blind-generate", "blind-score", "blind"):
        ap = sub.add_parser(c)
        ap.add_argument("--data", required=True, help="template dataset: its experiments and roles (its values are not used)")
        ap.add_argument("--set", required=True)
        ap.add_argument("--resolution", default="coarse")
        ap.add_argument("--seed", type=int, default=0, help="the workflow's seed (its signatures)")
        ap.add_argument("--base-off", default="")
        ap.add_argument("--registry", default=str(regmod.REGISTRY))
        ap.add_argument("--signatures", default=None, help="the workflow's runs.json (default OUT/../runs.json of the run command)")
        ap.add_argument("--dir", required=True, help="the blind test's directory (cases, answers, bank)")
        ap.add_argument("--cases", type=int, default=7)
        ap.add_argument("--specimens", default="3", help="numbers of specimens to draw from (comma list)")
        ap.add_argument("--draw-seed", type=int, default=1, help="seed of the draws (hidden effect sizes, noise, seeds)")
        ap.add_argument("--model-noise", type=float, default=0.05)
        ap.add_argument("--fmu", default=None)
        ap.add_argument("--export", default=None, help="blind-score: also copy cases + signature runs into this directory")
        sweep.add_arguments(ap)


def draw_cases(reg, n_cases, specimens, draw_seed):
    rng = random.Random(draw_seed)
    effects = [e.name for e in reg.effects]
    cases = []
    for k in range(n_cases):
        eff = reg.effect(effects[k % len(effects)])
        params = {}
        for p in eff.parameters:
            lo, hi = p.theta_bounds
            params[p.name] = p.from_theta(lo + (hi - lo) * (0.1 + 0.8 * rng.random()))
        factors = {f.name: math.exp(rng.uniform(*map(math.log, FACTOR_RANGE))) for f in reg.base_factors}
        n = rng.choice(specimens)
        cases.append({"case": k, "hidden": eff.name, "params": params, "factors": factors,
                      "noise": NOISE_LEVELS[(k // len(effects)) % len(NOISE_LEVELS)] if n_cases > len(effects) else rng.choice(NOISE_LEVELS),
                      "specimens": n, "seeds": [BLIND_SEED0 + 100 * draw_seed + 10 * k + j for j in range(n)],
                      "noise_seed": rng.randrange(1 << 30)})
    return cases


def case_runs(reg, tmpl, case, set_name, resolution, base_off):
    """{(exp id, seed): (scenario, overrides)} of a case's specimens."""
    out = {}
    for s in case["seeds"]:
        pt = regmod.Point(effect=case["hidden"], params=tuple(case["params"].items()), factors=tuple(case["factors"].items()), seed=s)
        for e in tmpl.experiments:
            out[(e.id, s)] = regmod.realise(reg, pt, e, set_name, resolution, base_off)
    return out


def case_dataset(tmpl, case, bank, runs_, case_dir):
    """The case's dataset: the template's features of each experiment (the specimens' mean,
    sd and n; each specimen's value times (1 + noise N(0, 1))), and for experiments with a
    tool curve one CSV per specimen, the run's curve inside its feature window with additive
    noise of noise × its peak force per sample (the reader derives the phase features)."""
    rng = np.random.default_rng(case["noise_seed"])
    exps = []
    for e in tmpl.experiments:
        feats = []
        for f in e.features:
            vals = []
            for s in case["seeds"]:
                r = bank.get(regmod.key_of(*runs_[(e.id, s)]))
                v = r["features"].get(f.name) if r else None
                if v is None or not math.isfinite(v):
                    break
                vals.append(v * (1.0 + case["noise"] * rng.standard_normal()))
            if len(vals) != len(case["seeds"]):
                continue
            m = float(np.mean(vals))
            sd = float(np.std(vals, ddof=1)) if len(vals) > 1 else abs(m) * case["noise"]
            feats.append(dsmod.Feature(f.name, f.unit, f.phase, m, max(sd, 1e-9 * max(abs(m), 1e-300)), len(vals),
                                       f"blind case {case['case']}", "sd of the specimens"))
        curves = []
        for s in case["seeds"]:
            r = bank.get(regmod.key_of(*runs_[(e.id, s)]))
            if not r or not r.get("curve"):
                curves = []
                break
            x, y = (np.asarray(v, float) for v in r["curve"])
            y = y + case["noise"] * float(np.max(y)) * rng.standard_normal(len(y))
            path = case_dir / "curves" / f"{e.id}-seed{s}.csv"
            dsmod.write_curve(path, x, y)
            curves.append(str(path))
        if curves:
            derived = dsmod.curve_features([dsmod.read_curve(c) for c in curves])
            have = {f.name for f in feats}
            feats += [f for n, f in derived.items() if n not in have]
        if feats:
            exps.append(dsmod.Experiment(e.id, e.scenario, e.role, feats, curves))
    return dsmod.Dataset(f"blind-{case['case']}", "blind test case (answer sealed apart)", "blind.py", exps)


def generate(args):
    reg = regmod.load(args.registry)
    tmpl = dsmod.load(args.data)
    base_off = tuple(x for x in args.base_off.split(",") if x)
    d = pathlib.Path(args.dir)
    d.mkdir(parents=True, exist_ok=True)
    cases = draw_cases(reg, args.cases, [int(x) for x in args.specimens.split(",")], args.draw_seed)
    path = pathlib.Path(args.fmu) if args.fmu else fmu.build()
    bank = rmod.Cache(d / "bank.json", rmod.fmu_tag(path))
    fails = []
    for c in cases:  # case by case: a case's files are written as soon as its runs are done
        runs_ = case_runs(reg, tmpl, c, args.set, args.resolution, base_off)
        fails += rmod.run_all(path, bank, list(runs_.values()), sweep.workers_of(args), f"blind bank, case {c['case']}")
        cd = d / f"case-{c['case']:03d}"
        ds = case_dataset(tmpl, c, bank, runs_, cd)
        dsmod.save(ds, cd / "dataset.toml")
        (cd / "answer.json").write_text(json.dumps(c, indent=1))
    print(f"blind-generate: {len(cases)} cases in {d} ({len(fails)} failed runs)", flush=True)
    return cases


def name_case(reg, sig_cache, tmpl_plan, ds, model_noise):
    sig = sg.build(ds, reg, tmpl_plan, sig_cache)
    return nm.rank(reg, sig, ds, model_noise), sig


def score(args):
    reg = regmod.load(args.registry)
    tmpl = dsmod.load(args.data)
    base_off = tuple(x for x in args.base_off.split(",") if x)
    d = pathlib.Path(args.dir)
    sig_path = pathlib.Path(args.signatures) if args.signatures else None
    if sig_path is None:
        raise SystemExit("--signatures RUNS.json: the workflow's run cache (out/discrepancy/.../runs.json)")
    import json as _j
    saved = _j.loads(sig_path.read_text())
    cache = type("C", (), {"get": lambda self, k: saved["runs"].get(k)})()
    plan_ = sg.plan(tmpl, reg, args.set, args.resolution, base_off, args.seed)
    return score_dir(reg, d, plan_, cache, args.model_noise)


def score_dir(reg, d, plan_, cache, model_noise=0.05, quiet=False):
    """Name every case of directory `d` from its dataset, then read its answer; the scores."""
    names = [e.name for e in reg.effects]
    conf = {h: {n: 0 for n in names} for h in names}
    results = []
    for cd in sorted(p for p in d.iterdir() if p.name.startswith("case-")):
        ds = dsmod.load(cd / "dataset.toml")
        # the template's plan keys by experiment id: the case's experiments are the template's
        plan_c = {k: v for k, v in plan_.items() if any(e.id == k[0] for e in ds.experiments)}
        res, sig = name_case(reg, cache, plan_c, ds, model_noise)
        ans = json.loads((cd / "answer.json").read_text())  # read only after naming
        conf[ans["hidden"]][res["named"]] += 1
        fits = {r["candidate"]: r for r in res["fits"]}
        ho = nm.rows(ds, sig, "held_out")
        g_base = nm.gap(ho, [sig[e.id]["y0"][i] for e, i, _ in ho])
        g_named = nm.gap(ho, nm.predict(reg, sig, fits[res["named"]], ho)) if ho else float("nan")
        rec = {}
        if res["named"] == ans["hidden"] and ans["hidden"] != "none":
            for p, v in ans["params"].items():
                got = fits[res["named"]]["params"][f"{res['named']}.{p}"]
                rec[p] = abs(got - v) / abs(v)
        results.append({"case": ans["case"], "hidden": ans["hidden"], "named": res["named"], "noise": ans["noise"],
                        "specimens": ans["specimens"], "delta_bic": res["delta_bic_none_minus_best"],
                        "held_out_gap_base": g_base, "held_out_gap_named": g_named, "param_rel_error": rec,
                        "ranking": [(r["candidate"], round(r["delta_bic"], 2)) for r in res["fits"]]})
        if not quiet:
            print(f"  case {ans['case']:3d}: hidden {ans['hidden']:22s} named {res['named']:22s} noise {ans['noise']:.2f} "
                  f"n {ans['specimens']} ΔBIC {res['delta_bic_none_minus_best']:7.1f}", flush=True)
    n = len(results)
    top1 = sum(r["hidden"] == r["named"] for r in results) / n if n else float("nan")
    nones = [r for r in results if r["hidden"] == "none"]
    fd = sum(r["named"] != "none" for r in nones) / len(nones) if nones else float("nan")
    right = [r for r in results if r["hidden"] == r["named"] and r["hidden"] != "none"]
    red = [1 - r["held_out_gap_named"] / r["held_out_gap_base"] for r in right
           if r["held_out_gap_base"] and math.isfinite(r["held_out_gap_named"])]
    recs = [v for r in right for v in r["param_rel_error"].values()]
    summary = {"cases": n, "top1": top1, "false_discovery_on_none": fd, "n_none": len(nones),
               "held_out_gap_reduction_median": float(np.median(red)) if red else None,
               "param_within_15pct": (sum(v <= 0.15 for v in recs) / len(recs)) if recs else None,
               "param_rel_error_median": float(np.median(recs)) if recs else None, "confusion": conf, "cases_detail": results}
    (d / "score.json").write_text(json.dumps(summary, indent=1))
    lines = ["# Blind test score", "", f"{n} cases: top-1 {top1:.0%}, false discoveries on none {fd:.0%} ({len(nones)} none cases)"
             + (f", held-out gap reduction (median, right effect named) {summary['held_out_gap_reduction_median']:.0%}" if red else "")
             + (f", parameters within 15 % {summary['param_within_15pct']:.0%} (median error {summary['param_rel_error_median']:.0%})" if recs else ""),
             "", "Confusion (rows hidden, columns named):", "", "| hidden \\ named | " + " | ".join(names) + " |",
             "|---|" + "---|" * len(names)]
    lines += [f"| {h} | " + " | ".join(str(conf[h][c]) for c in names) + " |" for h in names]
    (d / "score.md").write_text("\n".join(lines) + "\n")
    if not quiet:
        print("\n".join(lines), flush=True)
    return summary


def export(args):
    """Copy a scored blind directory's cases (dataset + sealed answer) and the workflow's
    signature runs (features only, the plan's keys) into --export DIR, with meta.json: what
    the reduced blind pytest reads (tests/python/test_discrepancy_blind.py)."""
    import shutil

    reg = regmod.load(args.registry)
    tmpl = dsmod.load(args.data)
    base_off = tuple(x for x in args.base_off.split(",") if x)
    src, dst = pathlib.Path(args.dir), pathlib.Path(args.export)
    dst.mkdir(parents=True, exist_ok=True)
    for cd in sorted(p for p in src.iterdir() if p.name.startswith("case-")):
        (dst / cd.name).mkdir(exist_ok=True)
        for f in ("dataset.toml", "answer.json"):
            shutil.copy(cd / f, dst / cd.name / f)
        if (cd / "curves").exists():
            shutil.copytree(cd / "curves", dst / cd.name / "curves", dirs_exist_ok=True)
    saved = json.loads(pathlib.Path(args.signatures).read_text())
    plan_ = sg.plan(tmpl, reg, args.set, args.resolution, base_off, args.seed)
    keep = {regmod.key_of(*v): {k: x for k, x in saved["runs"][regmod.key_of(*v)].items() if k != "curve"} for v in plan_.values()}
    (dst / "signature-runs.json").write_text(json.dumps({"fmu_sha256": saved["fmu_sha256"], "runs": keep}, indent=0))
    bank = json.loads((src / "bank.json").read_text())
    (dst / "meta.json").write_text(json.dumps({
        "template": str(pathlib.Path(args.data).resolve().relative_to(fmu.REPO)), "set": args.set, "resolution": args.resolution,
        "seed": args.seed, "base_off": list(base_off), "model_noise": args.model_noise, "draw_seed": args.draw_seed,
        "fmu_sha256": saved["fmu_sha256"], "bank_runs": len(bank["runs"]),
        "made_by": "python -m maizedem.discrepancy blind-generate ... then blind-score ... --export (docs/discrepancy.md)"}, indent=1))
    print(f"exported {src} to {dst}", flush=True)


def main(args):
    if args.cmd == "blind-generate":
        generate(args)
    elif args.cmd == "blind-score":
        score(args)
        if args.export:
            export(args)
    else:
        generate(args)
        score(args)
    return 0
