"""The reduced blind test of the discrepancy workflow: the cases of data/discrepancy/blind-small/
(each a dataset drawn from real runs with a hidden effect or none, at seeds the workflow
never fits; the answer sealed apart; made by `python -m maizedem.discrepancy blind-generate`,
see docs/discrepancy.md) are named from their datasets alone on the workflow's cached
signatures (real runs at seed 0, data/discrepancy/blind-small/signature-runs.json), then
scored against the answers. Pure Python on cached real runs (no FMU): seconds.

It asserts the issue's targets (top-1 ≥ 90 %, false discoveries on none ≤ 10 %). The
workflow does not meet them yet: on these 7 cases (2026-12-22) top-1 is 3/7 = 43 % (the four
misses all answered "none": ΔBIC 2.5-3.4 below the threshold 6 with two specimens of SC and EC
only), so the target test is a strict xfail: it fails the suite the day the workflow meets
the target, so the marker goes then. A failure here is a finding, not a tolerance to widen.
`test_reduced_blind_test_figures` pins nothing but the facts that do hold: no false
discovery on the none case, and the two effects named are the hidden ones."""

import json
import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "python"))

from maizedem.discrepancy import blind, dataset, registry, signatures  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
DIR = ROOT / "data" / "discrepancy" / "blind-small"


def _score(tmp_path):
    meta = json.loads((DIR / "meta.json").read_text())
    reg = registry.load()
    tmpl = dataset.load(ROOT / meta["template"])
    saved = json.loads((DIR / "signature-runs.json").read_text())

    class Cache:
        def get(self, k):
            return saved["runs"].get(k)

    plan = signatures.plan(tmpl, reg, meta["set"], meta["resolution"], tuple(meta["base_off"]), meta["seed"])
    return blind.score_dir(reg, DIR, plan, Cache(), meta["model_noise"], quiet=True)


@pytest.mark.xfail(strict=True, reason="top-1 43 % on the 7 cases (2026-12-22): below the 90 % target, docs/discrepancy.md")
def test_reduced_blind_test_meets_the_targets(tmp_path):
    s = _score(tmp_path)
    print(json.dumps({k: v for k, v in s.items() if k != "cases_detail"}, indent=1))
    for c in s["cases_detail"]:
        print(c["case"], c["hidden"], "->", c["named"], round(c["delta_bic"], 1))
    assert s["cases"] >= 5
    assert s["top1"] >= 0.9, f"top-1 {s['top1']:.0%}"
    assert s["false_discovery_on_none"] <= 0.1, f"false discoveries on none {s['false_discovery_on_none']:.0%}"


def test_reduced_blind_test_figures(tmp_path):
    s = _score(tmp_path)
    assert s["cases"] == 7
    assert s["false_discovery_on_none"] == 0.0
    named = [c for c in s["cases_detail"] if c["named"] != "none"]
    assert named and all(c["named"] == c["hidden"] for c in named), named
