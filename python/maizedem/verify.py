"""Main job (verification part): every built-in verification scenario through the MaizeLab
FMU (fmpy), compared with its analytic answer; report.json, report.md and plots.

    python -m maizedem.verify [--out out/verification] [--fmu path/to/MaizeLab.fmu]
"""

import argparse
import json
import pathlib
import subprocess
import sys
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from . import fmu  # noqa: E402

SCENARIOS = ["cantilever", "cantilever_stubby", "axial_bar", "torsion_bar", "tensile_break", "hertz_impact",
             "incline", "rigid_rotation"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default=str(fmu.REPO / "out" / "verification"))
    ap.add_argument("--fmu", default=None)
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = pathlib.Path(args.fmu) if args.fmu else fmu.build()
    print(f"FMU: {path}")
    rows = []
    for name in SCENARIOS:
        t0 = time.time()
        info = fmu.ScenarioInfo(path, name)
        probes = [f"probe_{k + 1}" for k in range(len(info.probe_names))]
        res = fmu.simulate(path, name, info.duration, samples=200, outputs=probes)
        label = dict(zip(probes, info.probe_names))
        units = dict(zip(probes, info.probe_units))
        fig, axes = plt.subplots(len(info.checks), 1, figsize=(6, 2.6 * len(info.checks)), squeeze=False)
        for ax, (var, expected, tol) in zip(axes[:, 0], info.checks):
            got = float(res[var][-1])
            ok = abs(got - expected) <= tol
            rel = abs(got - expected) / abs(expected) if expected else None
            rows.append({"scenario": name, "output": label.get(var, var), "unit": units.get(var, ""),
                         "analytic": expected, "simulated": got, "tolerance_abs": tol,
                         "rel_error": rel, "passed": ok, "seconds": round(time.time() - t0, 2)})
            ax.plot(res["time"], res[var], label="simulated")
            ax.axhline(expected, ls="--", color="k", lw=0.8, label="analytic")
            ax.axhspan(expected - tol, expected + tol, color="0.85", label="tolerance")
            ax.set_ylabel(f"{label.get(var, var)} [{units.get(var, '')}]", fontsize=8)
            ax.legend(fontsize=7)
            print(f"{name:<18} {label.get(var, var):<24} analytic {expected: .6e} simulated {got: .6e}  "
                  f"{'ok' if ok else 'FAIL'}")
        axes[-1, 0].set_xlabel("time [s]")
        axes[0, 0].set_title(f"{name}: simulated vs analytic")
        fig.tight_layout()
        fig.savefig(out / f"{name}.png", dpi=110)
        plt.close(fig)

    print("the same checks through the Rust library (cargo, release) ...", flush=True)
    rust = subprocess.run(["cargo", "run", "--release", "-p", "maizedem-lab", "--bin", "maizedem-verify"],
                          cwd=fmu.REPO, stdout=subprocess.PIPE, text=True)
    passed = sum(r["passed"] for r in rows)
    report = {"fmu": str(path), "metrics": rows, "summary": {"n": len(rows), "passed": passed},
              "rust_library_table": rust.stdout}
    (out / "report.json").write_text(json.dumps(report, indent=1))
    lines = ["# Verification scenarios: analytic vs simulated", "",
             f"Through the MaizeLab FMU with fmpy ({path.name}); {passed} of {len(rows)} checks pass.", "",
             "| scenario | output | analytic | simulated | rel. error | tolerance | result |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        rel = f"{r['rel_error']:.2e}" if r["rel_error"] is not None else "abs"
        lines.append(f"| {r['scenario']} | {r['output']} [{r['unit']}] | {r['analytic']:.6e} | {r['simulated']:.6e} "
                     f"| {rel} | ±{r['tolerance_abs']:.2e} | {'ok' if r['passed'] else '**FAIL**'} |")
    lines += ["", "Plots: one PNG per scenario in this folder.", "", "## Same checks through the Rust library",
              "", "```", rust.stdout.rstrip(), "```", ""]
    (out / "report.md").write_text("\n".join(lines))
    print(f"report: {out / 'report.md'}")
    return 0 if passed == len(rows) and rust.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
