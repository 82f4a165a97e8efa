"""How much of the validation score is one realisation: validation reports of the same set at
several seeds (`python -m maizedem.validate --seed K --out DIR`), side by side.

    python -m maizedem.seed_spread out/validation out/validation_seed1 out/validation_seed2 [--out FILE.md]

The calibrated set was fitted on seed 0's runs (the packing of the core and the drawn bond
strengths), then (fit 19) on the mean of seeds 0–2, and its stored point was picked among
realised iterates by their score, so those seeds' scores carry that choice; seed 3 and above
are independent samples of the same model. Prints (and
with --out writes) the score of each report, the metrics within 30 % at every seed, the score
of the features averaged over the seeds (the measured values are means over samples too, 10
stalks per internode in SC, LC, TB and DC, 3.5, or fits through them), and each metric that
crosses the 15 % or 30 % line between seeds with its errors. Post-processing only.
"""

import argparse
import json
import pathlib
import sys

BANDS = (0.15, 0.30)


def key(m):
    return (m["experiment"], m["internode"], m["quantity"])


def load(path):
    """(seed, {metric key: metric}) of one report directory or report.json."""
    p = pathlib.Path(path)
    rep = json.loads((p / "report.json" if p.is_dir() else p).read_text())
    return rep.get("options", {}).get("seed", 0), {key(m): m for m in rep["metrics"]}


def score(errors):
    return {f"within_{round(100 * b)}pct": sum(abs(e) <= b for e in errors) for b in BANDS}


def spread(loaded):
    """loaded: [(seed, {key: metric})]. Returns the per-seed scores, the counts within each
    band at every seed and at some seed, the score of the seed-mean features, and the metrics
    that cross a band between seeds."""
    reports = [(s, {k: m["rel_error"] for k, m in r.items()}) for s, r in loaded]
    keys = set.intersection(*(set(r) for _, r in reports)) if reports else set()
    scores = [{"seed": s, "n": len(r), **score(r.values())} for s, r in reports]
    mean_errors = {}
    for k in keys:
        ms = [r[k] for _, r in loaded]
        mean_errors[k] = sum(m["simulated"] for m in ms) / len(ms) / ms[0]["measured"] - 1.0
    every, some, crossing = {}, {}, []
    for b in BANDS:
        inside = {k: [abs(r[k]) <= b for _, r in reports] for k in keys}
        every[b] = sum(all(v) for v in inside.values())
        some[b] = sum(any(v) for v in inside.values())
    for k in sorted(keys, key=lambda k: (k[0], k[2], k[1])):
        errs = [r[k] for _, r in reports]
        lines = [b for b in BANDS if any(abs(e) <= b for e in errs) and not all(abs(e) <= b for e in errs)]
        if lines:
            crossing.append({"metric": k, "rel_errors": errs, "bands": lines})
    return {"common": len(keys), "scores": scores, "every": every, "some": some, "crossing": crossing,
            "mean": {"n": len(keys), **score(mean_errors.values())}, "mean_errors": mean_errors}


def markdown(res):
    lines = ["| seed | n | within 15 % | within 30 % |", "|---|---|---|---|"]
    lines += [f"| {s['seed']} | {s['n']} | {s['within_15pct']} | {s['within_30pct']} |" for s in res["scores"]]
    lines += ["", f"Of the {res['common']} metrics every report has: "
              + "; ".join(f"within {round(100 * b)} % at every seed {res['every'][b]}, at some seed {res['some'][b]}" for b in BANDS) + ".",
              "", f"The features averaged over the {len(res['scores'])} seeds against the measured means: "
              f"{res['mean']['within_15pct']} within 15 %, {res['mean']['within_30pct']} within 30 % of {res['mean']['n']}.",
              "", "Metrics that cross a line between seeds (rel. error per seed, in the order of the table above):", "",
              "| experiment | internode | quantity | rel. errors | of the mean | crosses |", "|---|---|---|---|---|---|"]
    for c in res["crossing"]:
        e, p, q = c["metric"]
        errs = " / ".join(f"{100 * x:+.1f} %" for x in c["rel_errors"])
        lines.append(f"| {e} | {p or '-'} | {q} | {errs} | {100 * res['mean_errors'][c['metric']]:+.1f} % | "
                     f"{', '.join(f'{round(100 * b)} %' for b in c['bands'])} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("reports", nargs="+", help="validation output directories (or their report.json)")
    ap.add_argument("--out", default=None, help="also write the tables to this markdown file")
    args = ap.parse_args(argv)
    try:
        reports = [load(p) for p in args.reports]
    except (OSError, ValueError, KeyError) as err:
        ap.error(f"cannot read a report: {err}")
    text = markdown(spread(reports))
    print(text, end="")
    if args.out:
        pathlib.Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
