"""Locate the gap: every dataset feature next to the model's (the base runs), its residual
z = (simulated − mean) / spread in specimen standard deviations, per experiment ×
internode × phase; a gap table (JSON + markdown) and a heat map (experiments × phases, the
RMS z of the phase's features, signed by their mean)."""

import json
import math

PHASE_ORDER = ("elastic", "peak", "post_peak", "plateau", "end", "whole")


def table(ds, values):
    """Rows {experiment, kind, internode, role, feature, unit, phase, measured, spread, n,
    simulated, z} for every feature; `values` {exp id: [simulated or None]}."""
    out = []
    for e in ds.experiments:
        for f, v in zip(e.features, values.get(e.id, [None] * len(e.features))):
            ok = v is not None and math.isfinite(v)
            out.append({"experiment": e.id, "kind": e.kind, "internode": e.internode, "role": e.role, "feature": f.name,
                        "unit": f.unit, "phase": f.phase, "measured": f.mean, "spread": f.spread, "n": f.n,
                        "simulated": v if ok else None, "z": f.z(v) if ok else None, "spread_source": f.spread_source})
    return out


def cells(rows):
    """{(experiment, phase): {"rms": .., "mean": .., "n": ..}}."""
    acc = {}
    for r in rows:
        if r["z"] is None:
            continue
        acc.setdefault((r["experiment"], r["phase"]), []).append(r["z"])
    return {k: {"rms": math.sqrt(sum(z * z for z in v) / len(v)), "mean": sum(v) / len(v), "n": len(v)} for k, v in acc.items()}


def markdown(rows, title="Gap table"):
    lines = [f"## {title}", "", "z = (simulated − measured mean) / spread (the specimens' standard deviation).", "",
             "| experiment | role | feature | phase | measured | spread | simulated | z |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        sim = f"{r['simulated']:.4g}" if r["simulated"] is not None else "not simulated"
        z = f"{r['z']:+.2f}" if r["z"] is not None else "-"
        lines.append(f"| {r['experiment']} | {r['role'].replace('_', ' ')} | {r['feature']} [{r['unit']}] | {r['phase']} | "
                     f"{r['measured']:.4g} | {r['spread']:.3g} | {sim} | {z} |")
    c = cells(rows)
    lines += ["", "Per experiment and phase: RMS z (mean z) of its features.", "",
              "| experiment | " + " | ".join(PHASE_ORDER) + " |", "|---|" + "---|" * len(PHASE_ORDER)]
    for eid in dict.fromkeys(r["experiment"] for r in rows):
        cellsrow = [f"{c[(eid, p)]['rms']:.2f} ({c[(eid, p)]['mean']:+.2f})" if (eid, p) in c else "" for p in PHASE_ORDER]
        lines.append(f"| {eid} | " + " | ".join(cellsrow) + " |")
    return lines


def heatmap(rows, path, title="Gap by experiment and phase (signed RMS z)"):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    c = cells(rows)
    exps = list(dict.fromkeys(r["experiment"] for r in rows))
    roles = {r["experiment"]: r["role"] for r in rows}
    m = np.full((len(exps), len(PHASE_ORDER)), np.nan)
    for i, e in enumerate(exps):
        for j, p in enumerate(PHASE_ORDER):
            if (e, p) in c:
                m[i, j] = math.copysign(c[(e, p)]["rms"], c[(e, p)]["mean"])
    lim = max(3.0, float(np.nanmax(np.abs(m))) if np.isfinite(m).any() else 3.0)
    fig, ax = plt.subplots(figsize=(1.3 * len(PHASE_ORDER) + 2.5, 0.45 * len(exps) + 1.6))
    im = ax.imshow(m, cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto")
    for i in range(len(exps)):
        for j in range(len(PHASE_ORDER)):
            if np.isfinite(m[i, j]):
                ax.text(j, i, f"{m[i, j]:+.1f}", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(PHASE_ORDER)), PHASE_ORDER)
    ax.set_yticks(range(len(exps)), [f"{e}{' (held out)' if roles[e] == 'held_out' else ''}" for e in exps])
    ax.set_title(title, fontsize=10)
    fig.colorbar(im, ax=ax, label="signed RMS z (simulated above measured > 0)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write(out, rows, extra=None):
    out.mkdir(parents=True, exist_ok=True)
    (out / "gap.json").write_text(json.dumps({"rows": rows, "cells": [{"experiment": k[0], "phase": k[1], **v} for k, v in cells(rows).items()],
                                             **(extra or {})}, indent=1))
    (out / "gap.md").write_text("\n".join(markdown(rows)) + "\n")
    heatmap(rows, out / "gap_heatmap.png")
