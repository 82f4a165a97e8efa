"""Pure-Python tests of the discrepancy workflow (python/maizedem/discrepancy): phase
detection on analytic curves, the dataset round trip, the thesis adapter, the registry's
override lists, and the BIC ranking on synthetic linear data with a known answer. Fast:
no FMU runs."""

import math
import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "python"))

from maizedem.discrepancy import dataset, name, phases, registry, thesis  # noqa: E402


def peak_curve(k=1e5, s1=2e-3, sp=3e-3, fp=250.0, s2=5e-3, fu=100.0, end=10e-3, n=400):
    """Linear rise k s to s1, a parabola to the peak (sp, fp), a linear fall to (s2, fu), a
    plateau at fu to `end`."""
    s = np.linspace(0, end, n)
    f1 = k * s1
    # parabola through (s1, f1) with its vertex at (sp, fp)
    a = (f1 - fp) / (s1 - sp) ** 2
    f = np.where(s <= s1, k * s, np.where(s <= sp, fp + a * (s - sp) ** 2,
                                          np.where(s <= s2, fp + (fu - fp) * (s - sp) / (s2 - sp), fu)))
    return s, f


def test_phases_of_a_peak_curve_are_found_where_they_are():
    s, f = peak_curve()
    ft = phases.features(s, f)
    assert ft["curve.elastic_stiffness"] == pytest.approx(1e5, rel=0.03)
    assert ft["curve.peak_force"] == pytest.approx(250.0, rel=0.01)
    assert ft["curve.peak_displacement"] == pytest.approx(3e-3, abs=1.5e-4)
    assert ft["curve.post_peak_drop"] == pytest.approx(0.6, abs=0.03)
    assert ft["curve.plateau_force"] == pytest.approx(100.0, rel=0.03)
    p = phases.split(s, f)
    # the elastic phase ends near s1 = 2 mm (the parabola leaves the line by 3 % of F_max there)
    assert 1.5e-3 < p["x"][p["elastic_end"]] < 2.6e-3
    assert 4.6e-3 < p["x"][p["trough"]] < 5.6e-3


def test_phases_follow_the_curve_not_fixed_ranges():
    # the same shape stretched 3x in displacement and 2x in force: phases move with it
    s, f = peak_curve()
    a, b = phases.features(s, f), phases.features(3 * s, 2 * f)
    assert b["curve.peak_displacement"] == pytest.approx(3 * a["curve.peak_displacement"], rel=0.02)
    assert b["curve.peak_force"] == pytest.approx(2 * a["curve.peak_force"], rel=1e-9)
    assert b["curve.elastic_stiffness"] == pytest.approx(2 / 3 * a["curve.elastic_stiffness"], rel=0.02)
    assert b["curve.post_peak_drop"] == pytest.approx(a["curve.post_peak_drop"], abs=1e-9)


def test_a_rising_curve_has_no_peak_and_noise_makes_none():
    s = np.linspace(0, 0.01, 300)
    f = 50 * (np.exp(s / 0.003) - 1)
    rng = np.random.default_rng(3)
    ft = phases.features(s, f * (1 + 0.005 * rng.standard_normal(len(s))))
    assert "curve.peak_force" not in ft and "curve.plateau_force" not in ft
    assert ft["curve.end_force"] == pytest.approx(f[-1], rel=0.02)


def test_dataset_round_trip_with_curves(tmp_path):
    curves = []
    for j, scale in enumerate((0.95, 1.0, 1.05)):
        s, f = peak_curve(fp=250 * scale, fu=100 * scale)
        p = tmp_path / "curves" / f"TB-{j}.csv"
        dataset.write_curve(p, s, f * 1.0)
        curves.append(str(p))
    ds = dataset.Dataset("t", "d", "src", [
        dataset.Experiment("TB-IN4", "TB?internode=4", "fitted",
                           [dataset.Feature("F_max", "N", "peak", 250.0, 20.0, 10, "x", "sd")], curves),
        dataset.Experiment("SC-IN4", "SC?internode=4", "held_out",
                           [dataset.Feature("work", "J", "whole", 6.0, 1.2, 10, "y", "assumed")])])
    # curve features are derived by the reader
    ds.experiments[0].features += list(dataset.curve_features([dataset.read_curve(c) for c in curves]).values())
    path = dataset.save(ds, tmp_path / "ds.toml")
    back = dataset.load(path)
    assert [e.id for e in back.experiments] == ["TB-IN4", "SC-IN4"]
    assert [e.role for e in back.experiments] == ["fitted", "held_out"]
    fa = {f.name: f for f in ds.experiments[0].features}
    fb = {f.name: f for f in back.experiments[0].features}
    assert fa.keys() == fb.keys()
    for k in fa:
        assert fb[k].mean == pytest.approx(fa[k].mean, rel=1e-12)
        assert fb[k].spread == pytest.approx(fa[k].spread, rel=1e-12)
        assert (fb[k].n, fb[k].phase) == (fa[k].n, fa[k].phase)
    pk = fb["curve.peak_force"]
    assert pk.n == 3 and pk.mean == pytest.approx(250.0, rel=0.01) and pk.spread == pytest.approx(12.5, rel=0.05)


def test_dataset_refuses_bad_input(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(f'schema = "{dataset.SCHEMA}"\n[[experiment]]\nid = "a"\nscenario = "SC?internode=4&set=reference"\nrole = "fitted"\n'
                   '[[experiment.feature]]\nname = "work"\nmean = 1.0\nspread = 0.1\nn = 3\n')
    with pytest.raises(dataset.DatasetError, match="workflow adds them"):
        dataset.load(bad)
    bad.write_text(bad.read_text().replace("&set=reference", "").replace("spread = 0.1", "spread = 0.0"))
    with pytest.raises(dataset.DatasetError, match="spread"):
        dataset.load(bad)


def test_thesis_adapter_reads_measurements_toml_as_a_dataset():
    from maizedem import measured
    ds = dataset.load(measured.DATA / "measurements.toml")
    n_table = sum(len(v) for v in measured.metrics_table().values())
    assert sum(len(e.features) for e in ds.experiments) == n_table
    assert {e.role for e in ds.experiments if e.kind == "CB"} == {"held_out"}
    ed = next(e for e in ds.experiments if e.id == "ED").features[0]
    # 95 % CI 58.2 N of the pooled mean, n = 20: sd = 58.2 √20 / 2.093 = 124.4 N (the file's sd_derived)
    assert ed.spread == pytest.approx(measured.MEAS["ED"]["pooled_sd_derived_N"], rel=2e-3)
    sc = next(e for e in ds.experiments if e.id == "SC-IN4").features
    assert all(f.spread == pytest.approx(thesis.ASSUMED_COV * f.mean) for f in sc)


def test_registry_realises_factors_before_effects():
    reg = registry.load()
    exp = dataset.Experiment("TB-IN4", "TB?internode=4", "fitted", [])
    pt = registry.Point(effect="skin_plastic_hinge", params=(("yield_strain", 0.03),), factors=(("skin_longitudinal", 1.2),), seed=7)
    scen, ovr = registry.realise(reg, pt, exp, "calibrated-coarse", "coarse", ("section_b_pith",))
    assert scen == "TB?internode=4&set=calibrated-coarse&resolution=coarse&seed=7"  # the pith applies to IN-6..10 only
    names = [o[0] for o in ovr]
    assert names.index("bond_class.skin_longitudinal.IN-4.youngs_modulus") < names.index("bond_class.skin_longitudinal.IN-4.yield_stress")
    assert ("bond_class.skin_longitudinal.IN-4.yield_stress", 0.03, "bond_class.skin_longitudinal.IN-4.youngs_modulus") in ovr
    # an effect that does not apply leaves the base run
    ec = dataset.Experiment("EC-steel-axial", "EC?sheet=steel&orientation=axial", "fitted", [])
    assert registry.realise(reg, registry.Point(effect="viscous_bonds"), ec, "s", "coarse") == \
        registry.realise(reg, registry.Point(), ec, "s", "coarse")


def synthetic(tmp_path, truth, theta_true, seed=0, n_exp=6, noise=0.02):
    """A registry with base factors g1, g2 and effects A, B (1 parameter each) and C (none),
    linear signatures drawn at random, data from `truth` at `theta_true`."""
    reg_path = tmp_path / "effects.toml"
    reg_path.write_text(f'''schema = "{registry.SCHEMA}"
[[base_factor]]
name = "g1"
scales = ["x"]
prior = [0.5, 2.0]
[[base_factor]]
name = "g2"
scales = ["y"]
prior = [0.5, 2.0]
[[effect]]
name = "none"
[[effect]]
name = "A"
experiments = ["SC"]
[[effect.parameter]]
name = "a"
override = ["z"]
prior = [0.1, 10.0]
nominal = 1.0
scale = "log"
[[effect]]
name = "B"
experiments = ["SC"]
[[effect.parameter]]
name = "b"
override = ["w"]
prior = [-1.0, 1.0]
nominal = 0.0
scale = "linear"
''')
    reg = registry.load(reg_path)
    rng = np.random.default_rng(seed)
    exps, sig = [], {}
    for k in range(n_exp):
        nf = 3
        y0 = rng.uniform(50, 150, nf)
        d = {"y0": list(y0), "J": {g: list(rng.normal(0, 30, nf)) for g in ("g1", "g2")},
             "delta": {c: list(rng.normal(0, 15, nf)) for c in ("A", "B")},
             "P": {"A": {"a": list(rng.normal(0, 20, nf))}, "B": {"b": list(rng.normal(0, 20, nf))}}}
        sig[f"SC-{k}"] = d
        exps.append((f"SC-{k}", nf, "fitted" if k < n_exp - 2 else "held_out"))
    # the truth: base factors ln k = (0.1, -0.15), the effect's theta
    th = np.array([0.1, -0.15])
    feats = {}
    for eid, nf, role in exps:
        d = sig[eid]
        y = np.array(d["y0"]) + np.array([d["J"]["g1"], d["J"]["g2"]]).T @ th
        if truth != "none":
            p = "a" if truth == "A" else "b"
            nom = 0.0
            y = y + np.array(d["delta"][truth]) + np.array(d["P"][truth][p]) * (theta_true - nom)
        sd = noise * np.abs(y) * math.sqrt(10)  # spread of 10 specimens whose mean has noise × y
        m = y + noise * np.abs(y) * rng.standard_normal(nf)
        feats[eid] = [dataset.Feature(f"f{i}", "N", "peak", float(m[i]), float(sd[i]), 10) for i in range(nf)]
    ds = dataset.Dataset("syn", "", "", [dataset.Experiment(eid, "SC?internode=4", role, feats[eid]) for eid, _, role in exps])
    return reg, sig, ds


@pytest.mark.parametrize("truth,theta", [("A", math.log(2.5)), ("B", 0.6), ("none", 0.0)])
def test_bic_ranking_names_the_known_effect_on_linear_data(tmp_path, truth, theta):
    reg, sig, ds = synthetic(tmp_path, truth, theta)
    res = name.rank(reg, sig, ds, model_noise=0.0)
    assert res["named"] == truth, res
    assert abs(sum(r["weight"] for r in res["fits"]) - 1) < 1e-12
    if truth != "none":
        fit = next(r for r in res["fits"] if r["candidate"] == truth)
        p = "a" if truth == "A" else "b"
        want = math.exp(theta) if truth == "A" else theta
        assert fit["params"][f"{truth}.{p}"] == pytest.approx(want, rel=0.15)
        # the held-out gap of the named effect is below the refitted base's
        ho = name.rows(ds, sig, "held_out")
        none = next(r for r in res["fits"] if r["candidate"] == "none")
        assert name.gap(ho, name.predict(reg, sig, fit, ho)) < name.gap(ho, name.predict(reg, sig, none, ho))
    else:
        assert res["delta_bic_none_minus_best"] < name.THRESHOLD


def test_blind_draws_cover_every_effect_with_seeds_the_workflow_never_fits(tmp_path):
    from maizedem.discrepancy import blind
    reg = registry.load()
    cases = blind.draw_cases(reg, 2 * len(reg.effects), [2, 3], draw_seed=5)
    assert [c["hidden"] for c in cases[:len(reg.effects)]] == [e.name for e in reg.effects]
    assert cases == blind.draw_cases(reg, 2 * len(reg.effects), [2, 3], draw_seed=5)  # reproducible
    seeds = [s for c in cases for s in c["seeds"]]
    assert len(set(seeds)) == len(seeds) and min(seeds) >= blind.BLIND_SEED0
    for c in cases:
        eff = reg.effect(c["hidden"])
        for p in eff.parameters:
            lo, hi = p.theta_bounds
            assert lo <= p.to_theta(c["params"][p.name]) <= hi
    # a case dataset from a fake bank: means of the specimens, curves written and read back
    tmpl = dataset.Dataset("t", "", "", [dataset.Experiment("TB-IN4", "TB?internode=4", "fitted",
                                                            [dataset.Feature("F_max", "N", "peak", 1.0, 1.0, 1)])])
    case = dict(cases[1], noise=0.01, seeds=[1001, 1002])
    s, f = peak_curve()
    bank, runs_ = {}, {}
    for k, seed in enumerate(case["seeds"]):
        key = ("TB?internode=4&seed=%d" % seed, ())
        runs_[("TB-IN4", seed)] = key
        bank[registry.key_of(*key)] = {"features": {"F_max": 240.0 + 20 * k}, "curve": [list(s), list(f)]}

    class Bank(dict):
        pass

    ds = blind.case_dataset(tmpl, case, Bank(bank), runs_, tmp_path)
    fs = {x.name: x for x in ds.experiments[0].features}
    assert fs["F_max"].mean == pytest.approx(250.0, rel=0.02) and fs["F_max"].n == 2
    assert fs["curve.peak_force"].mean == pytest.approx(250.0, rel=0.03)
    assert len(list((tmp_path / "curves").glob("*.csv"))) == 2
