"""Our TBBM at the thesis's resolution against the thesis's own EDEM results (6.1): the
reference set (Table 5.4) on the virtual IN-4, SC, TB and DC, through the MaizeLab FMU.

    python -m maizedem.edem_compare [--out out/edem] [--tb-fraction 0.4] [--jobs 1] [--dc-ends free] [--seeds 0]

Long (the thesis resolution has ~6× the spheres of the default and a ~2× smaller step):
run it by hand, not in CI. TB runs `--tb-fraction` of its 30 mm stroke by default (12 mm:
the EDEM peak is near 6 mm); `--tb-fraction 1` adds the ultimate force. Writes report.json
and report.md with the EDEM range, our value and the distance to the range for each seed
(`--seeds`), and our spread over the seeds.

DC runs with `ends=free` by default: EDEM's force "started to decrease gradually until
reaching zero around 100 mm" with an ultimate force of 36–61 N (6.1.3), which a sample with
free ends reproduces (67 N mean over 40–80 mm of blade travel at the thesis resolution),
while with the end layers held (`--dc-ends fixed`, the validation's default after 3.5's
real test) the blade drags the clamped skin columns over the whole passage (589 N mean over
40–80 mm at the coarse resolution; docs/thesis-resolution-vs-edem.md).
"""

import argparse
import json
import pathlib
import sys
import time

from . import fmu, measured, sweep, validate

EDEM = measured.load("edem_reference.toml")["reference"]


def extract(exp, run):
    """(quantity, unit, value) rows of one run (post-processing of the recorded curve)."""
    c = run["curves"]
    s, f = c["tool_displacement"], c["tool_force"]
    feats = validate.features(exp, 4, run)
    rows = []
    if exp == "SC":
        rows.append(("F_kappa_0.75", "N", feats.get(("F_kappa_0.75", "N"))))
    elif exp == "TB":
        rows += [("F_peak", "N", feats.get(("F_max", "N"))), ("DoP", "mm", feats.get(("DoP", "mm")))]
        s0, _ = validate.after_preload(s, f, validate.PRELOAD["TB"])
        if s0 is not None and s0[-1] >= 0.99 * validate.STROKE_TB_M:
            rows.append(("F_ultimate", "N", feats.get(("F_ultimate", "N"))))
    elif exp == "DC":
        # The cut is a train of spikes: the peak of the recorded curve (validate.SAMPLES points)
        # depends on where they fall (coarse IN-4 from maizedem-run: 1710 N at 200 samples,
        # 1842 N at 2000, 1854 N every step). EDEM's output interval is not in the thesis, so
        # both are reported.
        rows += [("F_peak", "N", float(f.max())), ("F_peak_every_step", "N", float(c["peak_force"][-1])),
                 ("work", "J", feats.get(("work", "J")))]
    return rows


EDEM_RANGES = {
    ("SC", "F_kappa_0.75"): ([EDEM["SC"]["F_at_kappa_0_75_mean_N"]] * 2, "6.1.1 (mean of 5 runs)"),
    ("TB", "F_peak"): (EDEM["TB"]["F_peak_range_N"], "6.1.2"),
    ("TB", "DoP"): ([EDEM["TB"]["DoP_approx_mm"]] * 2, "6.1.2 ('near 6 mm')"),
    ("TB", "F_ultimate"): (EDEM["TB"]["F_ultimate_range_N"], "6.1.2"),
    ("DC", "F_peak"): (EDEM["DC"]["F_peak_range_N"], "6.1.3"),
    ("DC", "F_peak_every_step"): (EDEM["DC"]["F_peak_range_N"], "6.1.3"),
    ("DC", "work"): (EDEM["DC"]["work_range_J"], "6.1.3"),
}


DC_ENDS = ("free", "fixed")  # DC's `ends` option, free first (the default here)


def scenario_specs(only="SC,TB,DC", dc_ends="free", seeds=(0,)):
    """(experiment, seed, scenario) of each run: IN-4 at the thesis resolution with the
    reference set, once per seed of the packing and the bond strengths (0, the default, is
    not written into the scenario)."""
    if dc_ends not in DC_ENDS:
        raise ValueError(f"dc_ends must be free or fixed, not {dc_ends!r}")
    if not seeds or any(not isinstance(k, int) or k < 0 for k in seeds) or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct non-negative integers, not {seeds!r}")
    extra = {"DC": f"&ends={dc_ends}"}
    known = sorted({e for e, _ in EDEM_RANGES})
    out = []
    for e in only.split(","):
        if e not in known:
            raise ValueError(f"no EDEM reference for experiment {e!r} (known: {', '.join(known)})")
        for k in seeds:
            out.append((e, k, f"{e}?internode=4&resolution=thesis&set=reference{extra.get(e, '')}" + (f"&seed={k}" if k else "")))
    return out


def spread(rows):
    """{(experiment, quantity): (min, max, n)} of our values over the seeds."""
    out = {}
    for r in rows:
        key = (r["experiment"], r["quantity"])
        lo, hi, n = out.get(key, (r["ours"], r["ours"], 0))
        out[key] = (min(lo, r["ours"]), max(hi, r["ours"]), n + 1)
    return out


def write(out, rows, runs):
    rows = sorted(rows, key=lambda r: (r["experiment"], r["quantity"], r["seed"]))
    (out / "report.json").write_text(json.dumps({"rows": rows, "runs": runs}, indent=1))
    lines = ["# Thesis resolution, IN-4, reference set: maizedem (TBBM) vs the thesis's EDEM (6.1)", "",
             "| experiment | quantity | seed | EDEM | ours | distance to the EDEM range | source |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        edem = f"{r['edem_min']:.4g}" if r["edem_min"] == r["edem_max"] else f"{r['edem_min']:.4g}–{r['edem_max']:.4g}"
        lines.append(f"| {r['experiment']} | {r['quantity']} [{r['unit']}] | {r['seed']} | {edem} | {r['ours']:.4g} | "
                     f"{100 * r['rel_distance_to_range']:+.1f} % | {r['source']} |")
    several = {k: v for k, v in spread(rows).items() if v[2] > 1}
    if several:
        lines += ["", "Spread of ours over the seeds (EDEM's ranges are over its five runs):", "",
                  "| experiment | quantity | seeds | ours min–max |", "|---|---|---|---|"]
        lines += [f"| {e} | {q} | {n} | {lo:.4g}–{hi:.4g} |" for (e, q), (lo, hi, n) in sorted(several.items())]
    lines += ["", "| scenario | dt [s] | simulated time [s] | wall [s] |", "|---|---|---|---|"]
    lines += [f"| `{r['spec']}` | {r['dt']:.3g} | {r['simulated_time']:.4g} | {r['seconds']} |" for r in runs]
    (out / "report.md").write_text("\n".join(lines) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(fmu.REPO / "out" / "edem"))
    ap.add_argument("--fmu", default=None)
    sweep.add_arguments(ap, jobs=1)
    ap.add_argument("--tb-fraction", type=float, default=0.4)
    ap.add_argument("--only", default="SC,TB,DC")
    ap.add_argument("--dc-ends", choices=DC_ENDS, default=DC_ENDS[0],
                    help="DC's end layers: free (EDEM's falling ultimate force, 6.1.3) or fixed (held, as 3.5's real test)")
    ap.add_argument("--seeds", default="0",
                    help="comma-separated seeds of the packing and bond strengths, one run each (EDEM's ranges are over five runs)")
    args = ap.parse_args(argv)
    try:
        seeds = tuple(int(k) for k in args.seeds.split(","))
    except ValueError:
        ap.error(f"--seeds: {args.seeds!r} is not a comma-separated list of integers")
    try:
        specs = scenario_specs(args.only, args.dc_ends, seeds)
    except ValueError as err:
        ap.error(str(err))
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = pathlib.Path(args.fmu) if args.fmu else fmu.build()
    rows, runs = [], []
    t0 = time.time()
    tasks = {(e, k, s): (str(path), s, "", args.tb_fraction if e == "TB" else 1.0) for e, k, s in specs}
    for (e, k, s), r, ex in sweep.run(validate.run_one, tasks, sweep.workers_of(args)):
        if ex is not None:
            raise SystemExit(f"{s}: {ex}")
        runs.append({"spec": s, "seconds": round(r["seconds"], 1), "dt": r["dt"], "simulated_time": r["duration"]})
        print(f"[{time.time() - t0:6.0f} s] {s}: {r['seconds']:.0f} s", flush=True)
        for q, u, v in extract(e, r):
            (lo, hi), src = EDEM_RANGES[(e, q)]
            dist = 0.0 if lo <= v <= hi else (v - hi) / hi if v > hi else (v - lo) / lo
            rows.append({"experiment": e, "quantity": q, "unit": u, "seed": k, "edem_min": lo, "edem_max": hi,
                         "ours": v, "rel_distance_to_range": dist, "source": src})
        write(out, rows, runs)  # after every run: a long job stopped early keeps what it has
    print((out / "report.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
