"""The Python side of the main job: the validation report (EC runs, the cheapest experiment)
with VTK frames, and the calibration's least-squares step on a problem with a known answer."""

import json
import math
import pathlib
import sys
import tomllib

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "python"))

from maizedem import measured, seed_spread, validate  # noqa: E402
from maizedem.calibrate import cli, config, fit, runs, setfile  # noqa: E402
from maizedem.calibrate.config import Config, State  # noqa: E402


def test_validation_report_and_vtk_frames(fmu_path, tmp_path):
    out, vtk = tmp_path / "report", tmp_path / "vtk"
    rc = validate.main(["--fmu", str(fmu_path), "--only", "EC", "--jobs", "1", "--out", str(out), "--vtk", str(vtk)])
    assert rc == 0
    rep = json.loads((out / "report.json").read_text())
    ms = rep["metrics"]
    assert len(ms) == 4 and {m["quantity"] for m in ms} == {f"bounce_{s}_{o}" for s in ("steel", "polyethylene") for o in ("axial", "radial")}
    for m in ms:
        assert set(m) == {"experiment", "internode", "quantity", "unit", "measured", "simulated", "rel_error", "source",
                          "role", "spread", "quasi_static"}
        assert m["unit"] == "mm" and m["experiment"] == "EC"
        assert m["role"] == "fitted" and m["quasi_static"] is None  # calibrated-coarse's fit refit EC; a dynamic test
        assert m["spread"]["lo"] < m["measured"] < m["spread"]["hi"]
        assert math.isclose(m["rel_error"], (m["simulated"] - m["measured"]) / m["measured"], rel_tol=1e-12)
        # a bounce from a 1 m drop is below 1 m and above nothing
        assert 0.0 < m["simulated"] < 1000.0
    s = rep["summary"]
    assert s["n"] == 4
    assert s["within_15pct"] == sum(abs(m["rel_error"]) <= 0.15 for m in ms)
    assert s["within_30pct"] == sum(abs(m["rel_error"]) <= 0.30 for m in ms)
    assert s["fitted"] == {k: s[k] for k in ("n", "within_15pct", "within_30pct")}
    assert s["held_out"] == {"n": 0, "within_15pct": 0, "within_30pct": 0}
    assert s["seed_used_in_fit"] is True and s["fit_seeds"] == [0, 1, 2]
    md = (out / "report.md").read_text()
    assert md.count("| EC |") == 4
    assert md.index("**Held out (validation): 0 metrics") < md.index("**Fitted (calibration, in-sample): 4 metrics")
    assert (out / "per_internode_bars.png").stat().st_size > 0
    for spec in validate.run_specs(["EC"], [], validate.DEFAULT_SET["coarse"], "coarse"):
        stem = pathlib.Path(validate.vtk_stem(vtk, spec[2]))
        frames = sorted(stem.parent.glob(stem.name + "_*_particles.vtk"))
        assert len(frames) == validate.VTK_FRAMES + 1, (spec, len(frames))
        assert "POINTS 23 " in frames[0].read_text()  # the ear: 23 spheres (Table 5.3)



def test_early_stop_keeps_the_features_of_the_whole_run(fmu_path):
    # SC IN-6, the cheapest compression: the stopped run ends one sample past κ = 0.75
    # (the scenario runs to κ = 0.80), and every feature equals that of the whole run
    spec = "SC?internode=6&set=calibrated-coarse&resolution=coarse"
    whole = validate.run_one(str(fmu_path), spec, early_stop=False)
    stopped = validate.run_one(str(fmu_path), spec)
    n_whole, n_stopped = len(whole["curves"]["time"]), len(stopped["curves"]["time"])
    assert n_whole == validate.SAMPLES + 1
    assert n_stopped < n_whole
    c = stopped["curves"]
    s0, _ = validate.after_preload(c["tool_displacement"], c["tool_force"], validate.PRELOAD["SC"])
    end = validate.feature_end_m(spec)
    assert s0[-1] > end >= s0[-2]  # stopped at the first sample past the end of the features
    # the same samples up to the stop
    for k in ("tool_displacement", "tool_force"):
        assert (c[k] == whole["curves"][k][:n_stopped]).all()
    f_whole, f_stopped = validate.features("SC", 6, whole), validate.features("SC", 6, stopped)
    assert set(f_whole) == {("F_kappa_0.75", "N"), ("work", "J")}
    assert f_stopped == f_whole
    assert validate.feature_end_m("DC?internode=6") is None  # DC's work is the whole run's


def test_seed_reaches_every_run_and_changes_the_realisation(fmu_path):
    specs = validate.run_specs(["SC", "LC", "TB", "DC", "CB", "ED", "EC"], [4, 8], "calibrated-coarse", "coarse", seed=2)
    assert len(specs) == 4 * 2 + 2 + 4
    assert all(s.endswith("&seed=2") for _, _, s in specs)
    assert not any("seed" in s for _, _, s in validate.run_specs(["SC", "EC"], [4], "calibrated-coarse", "coarse"))
    with pytest.raises(ValueError):
        validate.run_specs(["SC"], [4], "calibrated-coarse", "coarse", seed=-1)
    # SC IN-6 (the pith's packing and the drawn bond strengths): another seed is another
    # sample of the same model, so the features move, but by about the seed spread that
    # docs/calibration.md records (SC IN-4 F 2346 vs 2178 N, 7 %), not by a factor
    spec = "SC?internode=6&set=calibrated-coarse&resolution=coarse"
    f0 = validate.features("SC", 6, validate.run_one(str(fmu_path), spec))
    f1 = validate.features("SC", 6, validate.run_one(str(fmu_path), spec + "&seed=1"))
    for key in (("F_kappa_0.75", "N"), ("work", "J")):
        assert f1[key] != f0[key], key
        assert abs(f1[key] / f0[key] - 1.0) < 0.25, (key, f0[key], f1[key])


def test_seed_spread_counts_what_holds_at_every_seed(tmp_path):
    def report(seed, errs):
        ms = [{"experiment": e, "internode": p, "quantity": q, "measured": 10.0, "simulated": 10.0 * (1 + x), "rel_error": x}
              for (e, p, q), x in errs.items()]
        d = tmp_path / f"s{seed}"
        d.mkdir()
        (d / "report.json").write_text(json.dumps({"options": {"seed": seed}, "metrics": ms}))
        return d
    a, b, c, d = ("SC", 4, "work"), ("TB", 9, "DoP"), ("LC", 8, "F_max"), ("CB", 0, "F_max")
    r0 = report(0, {a: 0.10, b: 0.27, c: 0.40, d: 70.0})
    r1 = report(1, {a: -0.12, b: 0.31, c: 0.16, d: 60.0})
    res = seed_spread.spread([seed_spread.load(r0), seed_spread.load(r1)])
    assert [(s["seed"], s["within_15pct"], s["within_30pct"]) for s in res["scores"]] == [(0, 1, 2), (1, 1, 2)]
    assert res["common"] == 4
    assert res["every"] == {0.15: 1, 0.30: 1}  # only a holds at both seeds
    assert res["some"] == {0.15: 1, 0.30: 3}
    crossing = {c["metric"]: c["bands"] for c in res["crossing"]}
    assert crossing == {b: [0.30], c: [0.30]}
    # the mean of the simulated values over the seeds against the measured value
    assert res["mean_errors"][c] == pytest.approx(0.28) and res["mean_errors"][a] == pytest.approx(-0.01)
    assert res["mean"] == {"n": 4, "within_15pct": 1, "within_30pct": 3}
    md = seed_spread.markdown(res)
    assert "| TB | 9 | DoP | +27.0 % / +31.0 % | +29.0 % | 30 % |" in md
    out = tmp_path / "spread.md"
    assert seed_spread.main([str(r0), str(r1 / "report.json"), "--out", str(out)]) == 0
    assert out.read_text() == md


# A log-linear "model" with known factors and sensitivities, for the fit step. Columns:
# skin_transversal, skin_longitudinal, skin_longitudinal_stiffness, core, skin_particles,
# skin_geometry_contact (its bounds are 0.5-400; the common ones 0.02-5), core_particles.
KNOWN_TRUTH = [math.log(0.2), math.log(0.6), math.log(1.8), math.log(1.5), math.log(0.4), math.log(3.0), math.log(0.5)]
KNOWN_S = {("SC", "F", "N"): [0.6, 0.05, 0.0, 0.2, 0.15, 0.4, 0.5], ("SC", "W", "J"): [0.5, 0.1, 0.05, 0.3, 0.1, 0.1, 0.1],
           ("LC", "F", "N"): [0.4, 0.1, 0.0, 0.1, 0.4, 0.4, 0.05], ("TB", "F", "N"): [0.1, 0.8, 0.1, 0.05, 0.05, 0.05, 0.0],
           ("TB", "W", "J"): [0.2, 0.6, 0.3, 0.1, 0.1, 0.05, 0.02], ("LC", "W", "J"): [0.3, 0.2, 0.0, 0.4, 0.1, 0.05, 0.1],
           ("TB", "DoP", "mm"): [0.0, 0.1, -0.9, 0.0, 0.0, -1.2, 0.0], ("TB", "Fu", "N"): [0.1, 0.5, 0.0, 0.2, 0.1, 0.1, 0.05],
           ("LC", "Fc", "N"): [0.2, 0.1, 0.0, 0.3, 0.2, 0.1, 0.3]}


def test_calibration_step_recovers_known_factors():
    # A log-linear "model" with known sensitivities: the fit must return the factors that
    # make it equal to the "measurement" (the weak pull towards k = 1 moves them a little).
    sec = "A"
    groups = config.GROUPS[sec]
    truth, S = KNOWN_TRUTH, KNOWN_S
    assert groups[-2:] == ["skin_geometry_contact", "core_particles"] and len(groups) == 7
    sens = {sec: {k: dict(zip(groups, row)) for k, row in S.items()}}
    point = {k: (100.0, 100.0 * math.exp(sum(s * x for s, x in zip(row, truth)))) for k, row in S.items()}
    x = fit.fit_internode(Config(), 4, point, [0.0] * 7, sens[sec], step=5.0)
    for got, want in zip(x, truth):
        assert abs(got - want) < 0.05, (x, truth)
    # the trust region: no ln k moves by more than the step
    x1 = fit.fit_internode(Config(), 4, point, [0.0] * 7, sens[sec], step=0.5)
    assert max(abs(v) for v in x1) <= 0.5 + 1e-9 and min(x1) < -0.49
    # Broyden: after the update the sensitivities reproduce the realised step exactly
    old = ([0.0] * 7, {k: (100.0, 1.0) for k in S})
    dx = [0.3, -0.2, 0.25, 0.1, 0.4, 0.6, -0.3]
    new = (dx, {k: (100.0 * math.exp(sum(s * d for s, d in zip(row, dx)) + 0.05), 1.0) for k, row in S.items()})
    upd = fit.broyden(Config(), sens[sec], 4, old, new)
    for k in S:
        got = sum(upd[k][g] * d for g, d in zip(groups, dx))
        want = math.log(new[1][k][0] / old[1][k][0])
        assert abs(got - want) < 1e-12, (k, got, want)


def test_fit_holds_a_group_without_sensitivities_where_it_starts():
    """`--start-sensitivities` with tables from before a group existed (the shipped set's
    lack core_particles): that group must stay at its start value, not be pulled to k = 1,
    and the others still fit the known problem."""
    groups = config.GROUPS["A"]
    truth = KNOWN_TRUTH[:-1] + [math.log(0.5)]
    # the "model" does not depend on core_particles, and no row names it
    sens = {k: dict(zip(groups[:-1], row[:-1])) for k, row in KNOWN_S.items()}
    point = {k: (100.0, 100.0 * math.exp(sum(s * x for s, x in zip(row[:-1], truth[:-1])))) for k, row in KNOWN_S.items()}
    x = fit.fit_internode(Config(), 4, point, [0.0] * 6 + [math.log(0.5)], sens, step=5.0)
    assert x[-1] == math.log(0.5)
    for got, want in zip(x[:-1], truth[:-1]):
        assert abs(got - want) < 0.05, (x, truth)


def test_seed_mean_of_a_point_and_the_seeds_of_its_runs():
    """`--seeds`: every run of a point is repeated at each seed (seed 0 writes none) and its
    features are their mean; a feature one seed's run lacks is NaN, not the others' mean. The
    sensitivity runs stay at the first seed."""
    cfg = Config(seeds=(0, 3))
    point = runs.point_runs(cfg, State(), 1, {}, "coarse")
    assert [s for s, _ in point] == [f"{e}?internode=1&set=reference&resolution=coarse{k}"
                                    for k in ("", "&seed=3") for e in ("SC", "LC", "TB", "DC")]
    sens_specs = {s for s, _ in runs.sensitivity_runs(cfg, State(), {"A": {}}, "coarse")}
    assert sens_specs and not any("seed=" in s for s in sens_specs)

    class FakeCache:
        def __init__(self, data):
            self.data = data

        def get(self, s, o):
            return self.data.get(s)

    feats = {point[0][0]: {"F_kappa_0.75[N]": 100.0, "work[J]": 2.0}, point[4][0]: {"F_kappa_0.75[N]": 140.0},
             point[2][0]: {"DoP[mm]": 5.0}, point[6][0]: {"DoP[mm]": 7.0}}
    cache = FakeCache({s: {"features": f} for s, f in feats.items()})
    sc_tb = [point[i] for i in (0, 2, 4, 6)]
    got = runs.collect(cache, sc_tb)
    assert got[("SC", "F_kappa_0.75", "N")] == 120.0 and got[("TB", "DoP", "mm")] == 6.0
    assert math.isnan(got[("SC", "work", "J")])  # seed 3's SC run has no work
    # one seed: the run's own values, as before --seeds
    assert runs.collect(cache, [point[0]]) == {("SC", "F_kappa_0.75", "N"): 100.0, ("SC", "work", "J"): 2.0}


def test_start_sensitivities_carry_the_units_of_the_measured_metrics():
    sens = setfile.start_sensitivities(config.OUT_TOML)
    assert set(sens) == {"A", "B"}
    keys = set(sens["A"])
    assert ("TB", "DoP", "mm") in keys and ("SC", "F_kappa_0.75", "N") in keys and ("DC", "work", "J") in keys
    assert all(u is not None for _, _, u in keys)


def test_robust_loss_lets_an_unreachable_metric_go():
    """The known-factor problem above with one metric the model cannot reach (its measurement
    ×3, further out than SC F at IN-10, +113 %, is for the coarse ring): plain least squares
    spreads that error over the others and takes several of them out of 15 %; `--loss cauchy`
    (turning at ln 1.15) brings the eight consistent metrics within 5 % and leaves the ninth
    far off."""
    groups = config.GROUPS["A"]
    # without core_particles (its column 0): that group alone could bring the SC force in
    truth = KNOWN_TRUTH
    S = {k: row[:-1] + [0.0] for k, row in KNOWN_S.items()}
    sens = {k: dict(zip(groups, row)) for k, row in S.items()}
    point = {k: (100.0, 100.0 * math.exp(sum(s * x for s, x in zip(row, truth)))) for k, row in S.items()}
    outlier = ("SC", "F", "N")
    point[outlier] = (100.0, 3.0 * point[outlier][1])

    def errors(x):
        return {k: math.exp(sum(s * v for s, v in zip(S[k], x))) * 100.0 / m - 1 for k, (_, m) in point.items()}

    plain = errors(fit.fit_internode(Config(loss="linear"), 4, point, [0.0] * 7, sens, step=5.0))
    robust = errors(fit.fit_internode(Config(loss="cauchy"), 4, point, [0.0] * 7, sens, step=5.0))
    assert sum(abs(e) <= 0.15 for k, e in plain.items() if k != outlier) <= 4, plain
    assert all(abs(e) <= 0.05 for k, e in robust.items() if k != outlier), robust
    assert robust[outlier] < -0.6  # left at about 1/3 of its measurement


def test_factor_groups_compose_into_one_override_per_parameter():
    # the longitudinal skin's E_B carries both its group factor and the stiffness-only one;
    # its strengths only the first (so the failure strain moves with the stiffness factor)
    ref = config.bond_ref("skin_longitudinal")
    e = runs.entries(State(), 4, {"skin_longitudinal": 0.5, "skin_longitudinal_stiffness": 3.0})
    assert math.isclose(e["bond_class.skin_longitudinal.IN-4.youngs_modulus"], 1.5 * ref["youngs_modulus"], rel_tol=1e-12)
    assert math.isclose(e["bond_class.skin_longitudinal.IN-4.tensile_strength"], 0.5 * ref["tensile_strength"], rel_tol=1e-12)
    assert math.isclose(e["bond_class.skin_longitudinal.IN-4.shear_strength"], 0.5 * ref["shear_strength"], rel_tol=1e-12)
    # the order of the groups does not matter
    e2 = runs.entries(State(), 4, {"skin_longitudinal_stiffness": 3.0, "skin_longitudinal": 0.5})
    assert e == e2


def test_core_particles_scale_the_core_contacts_alone(tmp_path):
    """`core_particles` multiplies the core particles' E_P on top of `core` (in either order)
    and leaves the core bonds at `core`'s factor; the written set carries the product as
    `core_particle_youngs_modulus`, and a later `--start` reads the factor back."""
    out = tmp_path / "set.toml"
    cfg = Config(pith=True, out_toml=out)
    e_p = config.REF["material"]["stalk_core"]["youngs_modulus"]
    e = runs.entries(State(), 8, {"core": 0.5, "core_particles": 0.4})
    assert e == runs.entries(State(), 8, {"core_particles": 0.4, "core": 0.5})
    assert math.isclose(e["material.core.IN-8.youngs_modulus"], 0.2 * e_p, rel_tol=1e-12)
    for cls in ("core", "skin_core"):
        ref = config.bond_ref(cls)
        assert math.isclose(e[f"bond_class.{cls}.IN-8.youngs_modulus"], 0.5 * ref["youngs_modulus"], rel_tol=1e-12)
        assert math.isclose(e[f"bond_class.{cls}.IN-8.tensile_strength"], 0.5 * ref["tensile_strength"], rel_tol=1e-12)
    assert runs.entries(State(), 2, {"core_particles": 0.4}) == {"material.core.IN-2.youngs_modulus": 0.4 * e_p}
    assert runs.homogeneity({"core": 0.3, "core_particles": 0.2, "skin_transversal": 0.5}) == 0.8

    start = REPO / "data" / "parameters" / "calibrated-coarse.toml"
    state = State(yield_strain=setfile.start_fit_values(start, "skin_yield_strain"),
                  skin_hardening=setfile.start_fit_values(start, "skin_hardening"))
    x, ec, ed, chain = setfile.previous_fit(cfg, start)
    (_, x8, _, _), = fit.candidate_points(cfg, state, x, [], ["8:core_particles=0.4"], [8])[8]
    names = config.groups(cfg, "B")
    assert math.isclose(math.exp(x8[names.index("core_particles")]), 0.4, rel_tol=1e-12)
    history = {8: [(x[8], {("SC", "F_kappa_0.75", "N"): (1.2, 1.0)}), (x8, {("SC", "F_kappa_0.75", "N"): (1.0, 1.0)})]}
    factors = {p: dict(zip(config.groups(cfg, config.section(p)), x[p])) for p in range(1, 11)}
    factors[8] = dict(zip(names, x8))
    setfile.write_set(cfg, state, factors, ec, ed, {}, history, "python -m maizedem.calibrate --test", {8: history[8][1]},
                      "start", chain, (start.read_text(), [p for p in range(1, 11) if p != 8]), [], [], {8: ["try_1"]})
    written = tomllib.loads(out.read_text())
    k_core = written["fit"]["IN-8"]["factors"]["core"]
    assert written["fit"]["IN-8"]["factors"]["core_particles"] == 0.4
    assert math.isclose(written["internode"]["IN-8"]["core_particle_youngs_modulus"], 0.4 * k_core * e_p, rel_tol=1e-5)
    assert math.isclose(written["internode"]["IN-8"]["core"]["youngs_modulus"], k_core * config.bond_ref("core")["youngs_modulus"], rel_tol=1e-5)
    x_back, *_ = setfile.previous_fit(cfg, out)
    assert math.isclose(math.exp(x_back[8][names.index("core_particles")]), 0.4, rel_tol=1e-9)


def test_start_set_carries_its_factors_ec_and_ed():
    pith = setfile.start_has_pith(config.OUT_TOML)
    cfg = Config(pith=pith)
    x, ec, ed, chain = setfile.previous_fit(cfg, config.OUT_TOML)
    shipped = tomllib.loads(config.OUT_TOML.read_text())
    assert shipped.get("model", {}).get("section_b_pith", False) == pith
    for p in range(1, 11):
        k = shipped["fit"][f"IN-{p}"]["factors"]
        groups = config.groups(cfg, config.section(p))
        assert len(x[p]) == len(groups)
        for g, v in zip(groups, x[p]):
            assert math.isclose(math.exp(v), k.get(g, 1.0), rel_tol=1e-9), (p, g)
    assert ec["steel"]["restitution"] == shipped["interaction"]["ear_steel"]["restitution"]
    if ed is not None and ed.get("kept_reference"):
        assert ed["tensile_strength"] == shipped["bond_class"]["shank_ear"]["tensile_strength"]
        assert all(len(r) == 2 for r in ed["runs"]) and len(ed["runs"]) >= 2
    elif ed is not None:  # fitted (--ed-only): its values and its own command
        assert ed["tensile_strength"] == shipped["bond_class"]["shank_ear"]["tensile_strength"]
        assert ed["shank_modulus"] == shipped["bond_class"]["shank"]["youngs_modulus"] == shipped["bond_class"]["shank_ear"]["youngs_modulus"]
        assert ed["command"] == shipped["bond_class"]["shank_ear"]["command"] and all(len(r) == 2 for r in ed["runs"])
    assert chain[-1] == shipped["fit"]["command"] and all(c.startswith("python -m maizedem.calibrate") for c in chain)


def test_neighbour_starts_stay_in_the_section():
    x = {p: [0.1 * p] * 5 for p in range(1, 11)}
    assert [q for q, _ in fit.neighbour_starts(6, x)] == [7]  # IN-5 is Section A
    assert [q for q, _ in fit.neighbour_starts(5, x)] == [4]
    assert [q for q, _ in fit.neighbour_starts(8, x)] == [7, 9]
    assert [q for q, _ in fit.neighbour_starts(10, x)] == [9]
    x[9] = list(x[8])  # the same factors are not tried twice
    assert [q for q, _ in fit.neighbour_starts(8, x)] == [7]
    assert fit.point_score((None, {"a": (1.1, 1.0), "b": (1.2, 1.0), "c": (2.0, 1.0)})) == "1/2 of 3"


def test_ec_only_rewrites_just_the_ear_tables(tmp_path):
    """`--ec-only` replaces the two [interaction.ear_*] tables in place; everything else stays,
    and a later --start fit reads the values, residuals and command back."""
    path = tmp_path / "set.toml"
    path.write_text(config.OUT_TOML.read_text())
    ec_fit = {"steel": {"restitution": 0.31234, "residuals_pct": {"axial": 1.5, "radial": -2.25}},
           "polyethylene": {"restitution": 0.5, "residuals_pct": {"axial": 0.0, "radial": 3.0}}}
    setfile.rewrite_ec(path, ec_fit, "python -m maizedem.calibrate --ec-only")
    old, new = tomllib.loads(config.OUT_TOML.read_text()), tomllib.loads(path.read_text())
    assert new["interaction"]["ear_steel"]["restitution"] == 0.3123  # stored to 4 decimals
    assert new["interaction"]["ear_polyethylene"]["residuals_pct"] == {"axial": 0.0, "radial": 3.0}
    for key in ("ear_steel", "ear_polyethylene"):
        assert new["interaction"][key]["command"] == "python -m maizedem.calibrate --ec-only"
        old["interaction"].pop(key), new["interaction"].pop(key)
    assert new == old
    _, ec, _, _ = setfile.previous_fit(Config(), path)
    assert ec["steel"] == {"restitution": 0.3123, "residuals_pct": {"axial": 1.5, "radial": -2.25},
                           "command": "python -m maizedem.calibrate --ec-only"}
    assert "\n".join(setfile.ec_table("steel", "ear_steel", ec["steel"])) in path.read_text()



def test_ec_only_as_one_body_switches_the_model_table_on(tmp_path):
    """`--ec-only --ear-body-restitution` also writes `[model] ear_body_restitution = true`,
    keeping the set's other switches, and adds the table to a set without one."""
    ec_fit = {"steel": {"restitution": 0.3446, "residuals_pct": {"axial": 2.07, "radial": -1.85}},
           "polyethylene": {"restitution": 0.4179, "residuals_pct": {"axial": 3.54, "radial": -3.35}}}
    shipped = tomllib.loads(config.OUT_TOML.read_text())
    path = tmp_path / "set.toml"
    path.write_text(config.OUT_TOML.read_text())
    setfile.rewrite_ec(path, ec_fit, "python -m maizedem.calibrate --ec-only --ear-body-restitution", ear_body=True)
    new = tomllib.loads(path.read_text())
    assert new["model"]["ear_body_restitution"] is True
    assert new["model"]["section_b_pith"] == shipped["model"]["section_b_pith"]
    assert setfile.start_model_switch(path, "ear_body_restitution")
    # a set without [model]: the table goes in before the ear tables
    text = config.OUT_TOML.read_text()
    start = text.index("[model]")
    bare = text[:start] + text[text.index("\n[", start) + 1:]
    assert "model" not in tomllib.loads(bare)
    path.write_text(bare)
    setfile.rewrite_ec(path, ec_fit, "c", ear_body=True)
    new = tomllib.loads(path.read_text())
    assert new["model"] == {"source": new["model"]["source"], "ear_body_restitution": True}
    assert new["interaction"]["ear_steel"]["restitution"] == 0.3446
    assert "[model]" in path.read_text().split("[interaction.ear_steel]")[0]
    assert setfile.model_lines(False, False) == []


def test_ed_only_rewrites_just_the_shank_tables(tmp_path):
    """`--ed-only` replaces [bond_class.shank] and [bond_class.shank_ear] in place; everything
    else stays; a later --start fit carries the values, runs and command over, and writes the
    same tables again."""
    path = tmp_path / "set.toml"
    path.write_text(config.OUT_TOML.read_text())
    ed = {"tensile_strength": 34.8e6, "shank_modulus": 200e6, "force": 455.0, "runs": [[33.0, 426.0], [36.0, 476.7]]}
    setfile.rewrite_ed(path, ed, "python -m maizedem.calibrate --ed-only")
    old, new = tomllib.loads(config.OUT_TOML.read_text()), tomllib.loads(path.read_text())
    sh, se = new["bond_class"]["shank"], new["bond_class"]["shank_ear"]
    assert sh["youngs_modulus"] == se["youngs_modulus"] == 200e6 and se["tensile_strength"] == 34.8e6
    assert se["detachment_force_N"] == 455.0 and se["secant_runs"] == [[33.0, 426.0], [36.0, 476.7]]
    assert math.isclose(se["residual_pct"], 100 * (455.0 / 457.3 - 1), abs_tol=0.005)
    for key in ("shank", "shank_ear"):
        old["bond_class"].pop(key), new["bond_class"].pop(key)
    assert new == old
    _, _, back, _ = setfile.previous_fit(Config(), path)
    assert back == dict(ed, command="python -m maizedem.calibrate --ed-only")
    assert "\n".join(setfile.ed_tables(back, back["command"])) in path.read_text()
    with pytest.raises(SystemExit, match="no shank-ear strength"):
        setfile.rewrite_ed(path, {"kept_reference": True, "runs": [[45.0, 168.4]]}, "x")


def test_ed_fit_finds_the_strength_of_a_smooth_branch_and_reports_a_jump():
    """fit_ed's secant on ln F(ln S_T), with runs replaced by known force laws: a linear branch
    (the stretched shank: F = 17.9 N/MPa × S_T − 165 N, near the measured ones) is solved to
    the secant's tolerance; a jump that skips the measured force is reported, not fitted."""
    target = measured.MEAS["ED"]["pooled_mean_N"]

    class LawCache:
        """A cache that has every run already, its detachment force from `law` (so run_all
        runs nothing), and records the overrides asked for."""

        def __init__(self, law):
            self.law, self.seen = law, []

        def get(self, s, o):
            self.seen.append(o)
            s_t = float(o.split("bond_class.shank_ear.tensile_strength=")[1].split(";")[0])
            return {"features": {"F_detach[N]": self.law(s_t / 1e6)}}

    cache = LawCache(lambda mpa: 17.9 * mpa - 165.0)
    ed = fit.fit_ed("x.fmu", cache, spec_ed="ED?set=calibrated-coarse")
    assert abs(ed["force"] / target - 1) < 0.01, ed
    assert math.isclose(ed["tensile_strength"] / 1e6, (target + 165.0) / 17.9, rel_tol=0.01)
    assert ed["shank_modulus"] == fit.ED_SHANK_MODULUS and len(ed["runs"]) <= 5
    assert cache.seen and all("bond_class.shank.youngs_modulus=200000000" in o
                              and "bond_class.shank_ear.youngs_modulus=200000000" in o for o in cache.seen)
    assert fit.fit_ed("x.fmu", LawCache(lambda mpa: 180.0 if mpa < 60 else 900.0))["kept_reference"]


def test_pith_switches_the_runs_and_the_section_b_groups(tmp_path):
    # Off: the thesis's hollow Section B (no pith option, no core group there).
    off = Config(pith=False)
    assert "pith" not in runs.spec(off, "SC", 8, "coarse")
    assert "core" not in config.groups(off, "B") and "core" in config.groups(off, "A")
    # On: every run asks for the pith, Section B fits the core; a start set without a Section B
    # core starts it at the geometric mean of its Section A core factors.
    cfg = Config(pith=True)
    assert runs.spec(cfg, "LC", 8, "coarse").endswith("&pith=1")
    assert config.groups(cfg, "B")[-2:] == ["core", "core_particles"] and config.groups(cfg, "A") == config.GROUPS["A"]
    lines = ["[interaction]", "[bond_class.shank_ear]", "tensile_strength = 45e6", "[fit]", 'command = "python -m maizedem.calibrate"']
    for p in range(1, 11):
        core = f", core = {0.1 * p}" if p <= 5 else ""
        lines.append(f"[fit.IN-{p}]\nfactors = {{ skin_transversal = 0.5{core} }}")
    start = tmp_path / "start.toml"
    start.write_text("\n".join(lines) + "\n")
    assert not setfile.start_has_pith(start)
    x, _, _, _ = setfile.previous_fit(cfg, start)
    mean_a = sum(math.log(0.1 * p) for p in range(1, 6)) / 5
    for p in range(6, 11):
        k = dict(zip(config.groups(cfg, "B"), x[p]))
        assert math.isclose(k["core"], mean_a, rel_tol=1e-12) and math.isclose(k["skin_transversal"], math.log(0.5))
        assert k["skin_particles"] == 0.0  # not in the start set: the reference value
    # the overrides of the core group are the same for a Section B internode
    e = runs.entries(State(), 8, {"core": 0.25})
    assert set(e) == {"bond_class.core.IN-8.youngs_modulus", "bond_class.core.IN-8.tensile_strength",
                      "bond_class.skin_core.IN-8.youngs_modulus", "bond_class.skin_core.IN-8.tensile_strength",
                      "material.core.IN-8.youngs_modulus"}


def test_stored_point_needs_every_metric():
    # a point that lost a metric (its run ended early) cannot win by its smaller error sum
    full = ([0.0], {("SC", "F", "N"): (1.2, 1.0), ("SC", "W", "J"): (1.2, 1.0)})
    short = ([1.0], {("SC", "F", "N"): (1.0, 1.0)})
    better = ([2.0], {("SC", "F", "N"): (1.1, 1.0), ("SC", "W", "J"): (0.9, 1.0)})
    assert fit.best_point([short, full]) is full
    assert fit.best_point([full, short, better]) is better
    # then the count within 30 %: one metric far off does not outweigh several at +100 %
    mostly_good = ([3.0], {("SC", "F", "N"): (1.05, 1.0), ("SC", "W", "J"): (5.0, 1.0), ("LC", "F", "N"): (1.1, 1.0)})
    all_double = ([4.0], {("SC", "F", "N"): (2.0, 1.0), ("SC", "W", "J"): (2.0, 1.0), ("LC", "F", "N"): (2.0, 1.0)})
    assert fit.cost(mostly_good[1]) > fit.cost(all_double[1])
    assert fit.best_point([all_double, mostly_good]) is mostly_good


def test_curve_shape_is_a_ratio_of_features():
    # SC IN-4 (Table 5.1 d_IN 18.35 mm): W = 3 J, F = 2000 N measured; twice both simulated
    # gives the same fullness; LC without F_max has no LC ratio
    d = 18.35e-3
    ms = [{"experiment": "SC", "internode": 4, "quantity": "work", "measured": 3.0, "simulated": 6.0},
          {"experiment": "SC", "internode": 4, "quantity": "F_kappa_0.75", "measured": 2000.0, "simulated": 4000.0},
          {"experiment": "LC", "internode": 8, "quantity": "F_constant", "measured": 60.0, "simulated": 10.0},
          {"experiment": "LC", "internode": 8, "quantity": "F_max", "measured": 120.0, "simulated": 100.0},
          {"experiment": "LC", "internode": 9, "quantity": "F_constant", "measured": 50.0, "simulated": 10.0}]
    rows = {r["internode"]: r for r in validate.curve_shape(ms)}
    assert set(rows) == {4, 8}
    want = 3.0 / (2000.0 * 0.75 * d)
    assert all(math.isclose(v, want, rel_tol=1e-9) for v in rows[4]["SC_fullness"])
    assert rows[8]["LC_constant_over_max"] == [0.5, 0.1] and "SC_fullness" not in rows[8]


def test_report_groups_count_each_metric_once_per_group():
    ms = [{"experiment": e, "internode": p, "rel_error": r}
          for e, p, r in [("SC", 1, 0.1), ("SC", 7, 0.2), ("TB", 7, -0.4), ("LC", 5, 0.16), ("EC", 0, 0.01), ("CB", 0, 2.0)]]
    g = validate.summary_by_group(ms)
    assert list(g)[:3] == ["Section A", "Section B", "EC, ED, CB"]
    assert g["Section A"] == {"n": 2, "within_15pct": 1, "within_30pct": 2}
    assert g["Section B"] == {"n": 2, "within_15pct": 0, "within_30pct": 1}
    assert g["EC, ED, CB"] == {"n": 2, "within_15pct": 1, "within_30pct": 1}
    assert g["TB Section B"]["n"] == 1 and g["SC Section B"]["within_30pct"] == 1
    assert validate.model_effects("reference") == [] and validate.model_effects("calibrated-thesis") == []


def test_tb_features_of_a_known_curve():
    # piecewise-linear TB curve: 1 mm of free travel, a ramp to 150 N at 6 mm after contact,
    # a linear drop to 90 N at 16 mm, then flat to the end of the 30 mm stroke; past the
    # stroke (the run's margin) a rise to 400 N that is not part of the test
    import numpy as np
    s = np.linspace(0.0, 0.036, 3601)
    x = s - 0.001
    x_pre0 = 0.006 * validate.PRELOAD["TB"] / 150.0
    f = np.interp(x, [-1.0, 0.0, 0.006, 0.016, x_pre0 + 0.0301, 0.035, 1.0], [0.0, 0.0, 150.0, 90.0, 90.0, 400.0, 400.0])
    feats = validate.features("TB", 4, {"curves": {"tool_displacement": s, "tool_force": f}, "spec": "TB?internode=4"})
    x_pre = 0.006 * validate.PRELOAD["TB"] / 150.0  # where the preload is reached
    assert abs(feats[("F_max", "N")] - 150.0) < 1e-9
    assert abs(feats[("DoP", "mm")] - (6.0 - 1e3 * x_pre)) < 0.011  # sample spacing 0.01 mm
    assert abs(feats[("F_ultimate", "N")] - 90.0) < 1e-9
    # work over the 30 mm after the preload point: trapezoids of the three pieces
    end = x_pre + validate.STROKE_TB_M
    exact = (150.0 * 0.006 / 2 - validate.PRELOAD["TB"] * x_pre / 2) + (150.0 + 90.0) / 2 * 0.010 + 90.0 * (end - 0.016)
    assert abs(feats[("work", "J")] - exact) / exact < 2e-3


def test_partial_fit_copies_the_tables_of_internodes_it_did_not_fit():
    # the internode's table and its sub-tables, verbatim and in order; nothing of the next
    # internode or of [fit]
    text = ("[internode.IN-8]\nsource = \"x\"\nskin_particle_youngs_modulus = 5.4e+06\n\n"
            "[internode.IN-8.core]\nyoungs_modulus = 4.71565e+06\n\n"
            "[internode.IN-80]\nyoungs_modulus = 1\n\n[internode.IN-9]\nyoungs_modulus = 2\n\n"
            "[fit]\ncommand = \"c\"\n\n[fit.IN-8]\nfactors = { core = 1.17891 }\n")
    assert setfile.toml_tables(text, "internode.IN-8") == [
        "[internode.IN-8]", "source = \"x\"", "skin_particle_youngs_modulus = 5.4e+06", "",
        "[internode.IN-8.core]", "youngs_modulus = 4.71565e+06", ""]
    assert setfile.toml_tables(text, "fit.IN-8") == ["[fit.IN-8]", "factors = { core = 1.17891 }"]
    # on the shipped set: every internode has both tables, and they parse on their own
    shipped = (config.OUT_TOML).read_text()
    for p in range(1, 11):
        for name in (f"internode.IN-{p}", f"fit.IN-{p}"):
            block = setfile.toml_tables(shipped, name)
            assert block and block[0] == f"[{name}]", name
            tomllib.loads("\n".join(block))


def test_tool_contact_at_reference_undoes_the_soft_skin_for_the_tool_only():
    cfg = Config()
    names = config.groups(cfg, "A")
    i, j = names.index("skin_geometry_contact"), names.index("skin_particles")
    x = {p: [0.0] * len(names) for p in range(1, 6)}
    x.update({p: [0.0] * len(config.groups(cfg, "B")) for p in range(6, 11)})
    x[4][j] = math.log(0.0229)  # the shipped IN-4 skin E_P factor
    x[5][j] = math.log(0.001)  # 1 / 0.001 = 1000 lies beyond the group's upper bound (400)
    out = fit.tool_contact_at_reference(cfg, x, [4, 5, 8])
    assert math.isclose(math.exp(out[4][i]), 1 / 0.0229, rel_tol=1e-12)  # E* of skin–steel back at E_P x 1
    assert math.isclose(math.exp(out[5][i]), 400.0, rel_tol=1e-12)
    assert out[4][j] == x[4][j] and out[3] == x[3] and out[8] == x[8]  # only that factor, only fitted Section A
    assert x[4][i] == 0.0  # the start is not changed in place


def test_a_start_set_point_that_wins_is_written_back_verbatim(tmp_path):
    """`--tool-contact-at-reference` keeps the start set's own point as a candidate: when it is
    stored, the internode's tables are the start set's text, the fit table names every point
    and `factors_start` is the point the fit started from (the changed one)."""
    out = tmp_path / "set.toml"
    cfg = Config(pith=setfile.start_has_pith(config.OUT_TOML), out_toml=out)
    start = REPO / "data" / "parameters" / "calibrated-coarse.toml"
    # a marker only the start set's text has: re-deriving the tables from the factors would lose it
    text = start.read_text().replace("[internode.IN-4]\n", "[internode.IN-4]\n# as the start set wrote it\n", 1)
    assert "# as the start set wrote it" in text
    x, ec, ed, chain = setfile.previous_fit(cfg, start)
    state = State(yield_strain=setfile.start_fit_values(start, "skin_yield_strain"))  # as main() reads them
    moved = fit.tool_contact_at_reference(cfg, x, [4])
    own = {("SC", "work", "J"): (6.0, 6.27)}
    changed = {("SC", "work", "J"): (9.0, 6.27)}
    history = {4: [(x[4], own), (moved[4], changed)]}
    best = {4: history[4][0]}
    factors = {p: dict(zip(config.groups(cfg, config.section(p)), x[p])) for p in range(1, 11)}
    setfile.write_set(cfg, state, factors, ec, ed, {}, history, "python -m maizedem.calibrate --test", best, "start", chain,
                      (text, [p for p in range(1, 11) if p != 4]), [4], [4])
    written = out.read_text()
    assert setfile.toml_tables(written, "internode.IN-4") == setfile.toml_tables(text, "internode.IN-4")
    assert "# as the start set wrote it" in written
    fit4 = tomllib.loads(written)["fit"]["IN-4"]
    assert set(k for k in fit4 if k.startswith("residuals_pct")) == {"residuals_pct_start_set_stored", "residuals_pct_start"}
    assert math.isclose(fit4["residuals_pct_start"]["SC.work"], 100 * (9.0 / 6.27 - 1), abs_tol=0.05)
    k = fit4["factors_start"]["skin_geometry_contact"]
    assert math.isclose(k, 1 / fit4["factors"]["skin_particles"], rel_tol=1e-5)  # the changed start


def test_a_verbatim_internode_keeps_its_hinge_line_as_written():
    """An internode stored at the start set's own point, with the start set's own hinge, keeps
    its `plastic` line as written: re-deriving it from E_B read back at 6 digits moved IN-2's
    yield stress from 5.07067e7 to 5.07066e7 (a perturbation of a fracture run). A changed
    yield strain still writes the new line."""
    start = config.OUT_TOML
    text = start.read_text()
    state = State(yield_strain=setfile.start_fit_values(start, "skin_yield_strain"),
                  skin_hardening=setfile.start_fit_values(start, "skin_hardening"))
    hinged = sorted(state.yield_strain)
    assert hinged
    for p in hinged:
        block = setfile.toml_tables(text, f"internode.IN-{p}")
        assert setfile.with_yield(state, block, p, text) == block, p
    p = hinged[0]
    state.yield_strain[p] *= 2
    block = setfile.toml_tables(text, f"internode.IN-{p}")
    changed = [line for line in setfile.with_yield(state, block, p, text) if line.startswith("plastic")]
    assert len(changed) == 1 and changed[0] not in block


def test_start_at_sets_the_named_factors_of_one_fitted_internode():
    """`--start-at 9:skin_longitudinal=0.07,skin_longitudinal_stiffness=2`: those two factors of
    IN-9, its other groups and the other internodes from the start; the start is named in
    State.start_from (written as `start_from`); a wrong internode, group or factor is an error."""
    cfg, state = Config(pith=True), State()
    names = config.groups(cfg, "B")
    x = {p: [0.1 * p] * len(config.groups(cfg, config.section(p))) for p in range(1, 11)}
    out = fit.start_at(cfg, state, x, ["9:skin_longitudinal=0.07, skin_longitudinal_stiffness=2"], [9, 10])
    i, j = names.index("skin_longitudinal"), names.index("skin_longitudinal_stiffness")
    assert math.isclose(math.exp(out[9][i]), 0.07, rel_tol=1e-12) and math.isclose(math.exp(out[9][j]), 2.0, rel_tol=1e-12)
    assert [v for k, v in enumerate(out[9]) if k not in (i, j)] == [0.9] * (len(names) - 2)
    assert out[10] == x[10] and x[9] == [0.9] * len(names)  # the start is not changed in place
    assert state.start_from[9] == "--start-at 9:skin_longitudinal=0.07, skin_longitudinal_stiffness=2"
    for bad, why in (("8:core=0.5", "not fitted"), ("9:skin_geometry_contact=2", "not a group"),
                     ("9:core=9", "within its bounds"), ("9:core=-1", "within its bounds"), ("nine:core=1", "expected"),
                     ("9:core=x", "within its bounds")):
        with pytest.raises(SystemExit, match=why):
            fit.start_at(cfg, State(), x, [bad], [9, 10])
    with pytest.raises(SystemExit, match="has a start already"):
        fit.start_at(cfg, State(), x, ["10:core=0.5", "10:skin_particles=0.5"], [9, 10])


def test_skin_yield_candidate_is_written_and_read_back(tmp_path):
    """`--skin-yield-strains`: a candidate stored at the start factors writes IN-4's longitudinal
    skin elastic–plastic (σ_y = ε_y E_B, the same rule as the runs' overrides), names the point
    in the fit table, and a later `--start` reads the strain back; bad strains are refused."""
    out = tmp_path / "set.toml"
    cfg = Config(pith=setfile.start_has_pith(config.OUT_TOML), out_toml=out)
    state = State(yield_strain={4: 0.045})
    start = REPO / "data" / "parameters" / "calibrated-coarse.toml"
    text = start.read_text()
    x, ec, ed, chain = setfile.previous_fit(cfg, start)
    elastic = {("TB", "DoP", "mm"): (16.6, 6.57)}
    plastic = {("TB", "DoP", "mm"): (6.8, 6.57)}
    history = {4: [(x[4], elastic), (x[4], plastic)]}
    best = {4: history[4][1]}
    factors = {p: dict(zip(config.groups(cfg, config.section(p)), x[p])) for p in range(1, 11)}
    setfile.write_set(cfg, state, factors, ec, ed, {}, history, "python -m maizedem.calibrate --test", best, "start", chain,
                      (text, [p for p in range(1, 11) if p != 4]), [], [], {4: ["skin_yield_0p045"]})
    written = tomllib.loads(out.read_text())
    sl = written["internode"]["IN-4"]["skin_longitudinal"]
    assert math.isclose(sl["plastic"]["yield_stress"], 0.045 * sl["youngs_modulus"], rel_tol=1e-5)
    assert sl["plastic"]["hardening_modulus"] == 0.0
    assert "plastic" not in written["internode"]["IN-5"]["skin_longitudinal"]
    fit4 = written["fit"]["IN-4"]
    assert fit4["skin_yield_strain"] == 0.045
    assert set(k for k in fit4 if k.startswith("residuals_pct")) == {"residuals_pct_start", "residuals_pct_skin_yield_0p045_stored"}
    assert setfile.start_fit_values(out, "skin_yield_strain") == {**setfile.start_fit_values(start, "skin_yield_strain"), 4: 0.045}  # the others kept
    k4 = {g: math.exp(v) for g, v in factors[4].items()}
    y = runs.entries(state, 4, k4)["bond_class.skin_longitudinal.IN-4.yield_stress"]
    assert math.isclose(y, sl["plastic"]["yield_stress"], rel_tol=1e-5)
    assert "yield_stress" not in "".join(runs.entries(state, 4, k4, yield_strain=0.0))  # 0 = elastic
    for argv, why in ((["--skin-yield-strains", "0.045"], "needs --start"),
                      (["--start", str(start), "--skin-yield-strains", "0.045,x"], "give yield strains"),
                      (["--start", str(start), "--skin-yield-strains", "0.045,1.5"], "between 0 and 1"),
                      (["--start", str(start), "--skin-yield-strains", "0.045", "--start-at", "4:core=1"], "a step of its own")):
        with pytest.raises(SystemExit, match=why):
            cli.main(argv)


def test_softening_hinge_is_tried_written_and_read_back(tmp_path):
    """`--try 9:skin_yield_strain=0.015,skin_hardening=-0.1`: the candidate carries the plastic
    modulus, its runs get H = h E_B (the same E_B as σ_y), the written set has it in IN-9's
    plastic line and `skin_hardening` in its fit table, a later `--start` reads it back; a
    modulus at or below −E_B, or a hardening without a yield, is refused."""
    out = tmp_path / "set.toml"
    cfg = Config(pith=setfile.start_has_pith(config.OUT_TOML), out_toml=out)
    state = State()  # the test's start: elastic
    start = REPO / "data" / "parameters" / "calibrated-coarse.toml"
    x, ec, ed, chain = setfile.previous_fit(cfg, start)
    c = fit.candidate_points(cfg, state, x, [], ["9:skin_yield_strain=0.015,skin_hardening=-0.1"], [9])
    assert c[9] == [("try_1", x[9], 0.015, -0.1)]
    for bad, why in (("9:skin_yield_strain=0.015,skin_hardening=-1", "above -1"),
                     ("9:skin_hardening=-0.1", "needs a yield strain")):  # the test's start: elastic
        with pytest.raises(SystemExit, match=why):
            fit.candidate_points(cfg, state, x, [], [bad], [9])
    k9 = {g: math.exp(v) for g, v in zip(config.groups(cfg, config.section(9)), x[9])}
    e = runs.entries(state, 9, k9, yield_strain=0.015, hardening=-0.1)
    e_b = e["bond_class.skin_longitudinal.IN-9.youngs_modulus"]
    assert math.isclose(e["bond_class.skin_longitudinal.IN-9.yield_stress"], 0.015 * e_b, rel_tol=1e-12)
    assert math.isclose(e["bond_class.skin_longitudinal.IN-9.hardening_modulus"], -0.1 * e_b, rel_tol=1e-12)
    assert not any("hardening" in k for k in runs.entries(state, 9, k9, yield_strain=0.0, hardening=-0.1))  # elastic
    assert not any("hardening" in k for k in runs.entries(state, 9, k9, yield_strain=0.015))  # perfectly plastic

    # stored: IN-9 with the tried hinge (the candidate step's choice), the others' hinges from the start set
    state.yield_strain.update({**setfile.start_fit_values(start, "skin_yield_strain"), 9: 0.015})
    state.skin_hardening.update({9: -0.1})
    history = {9: [(x[9], {("TB", "DoP", "mm"): (29.4, 4.5)}), (x[9], {("TB", "DoP", "mm"): (5.0, 4.5)})]}
    factors = {p: dict(zip(config.groups(cfg, config.section(p)), x[p])) for p in range(1, 11)}
    setfile.write_set(cfg, state, factors, ec, ed, {}, history, "python -m maizedem.calibrate --test", {9: history[9][1]},
                      "start", chain, (start.read_text(), [p for p in range(1, 11) if p != 9]), [], [9], {9: ["try_1"]})
    written = tomllib.loads(out.read_text())
    pl = written["internode"]["IN-9"]["skin_longitudinal"]["plastic"]
    e_b = written["internode"]["IN-9"]["skin_longitudinal"]["youngs_modulus"]
    assert math.isclose(pl["yield_stress"], 0.015 * e_b, rel_tol=1e-5)
    assert math.isclose(pl["hardening_modulus"], -0.1 * e_b, rel_tol=1e-5)
    assert written["fit"]["IN-9"]["skin_hardening"] == -0.1
    assert setfile.start_fit_values(out, "skin_hardening") == {**setfile.start_fit_values(start, "skin_hardening"), 9: -0.1}
    assert setfile.start_fit_values(out, "skin_yield_strain")[9] == 0.015


def test_shipped_plastic_skins_follow_their_yield_strains():
    """Every internode of the shipped set with a `skin_yield_strain` has σ_y = ε_y E_B in its
    longitudinal skin table, and the others are elastic."""
    shipped = tomllib.loads(config.OUT_TOML.read_text())
    strains = setfile.start_fit_values(config.OUT_TOML, "skin_yield_strain")
    hardening = setfile.start_fit_values(config.OUT_TOML, "skin_hardening")
    assert set(hardening) <= set(strains)  # a hardening only with a yield
    for p in range(1, 11):
        sl = shipped["internode"][f"IN-{p}"]["skin_longitudinal"]
        if p in strains:
            assert math.isclose(sl["plastic"]["yield_stress"], strains[p] * sl["youngs_modulus"], rel_tol=1e-5), p
            h = hardening.get(p, 0.0)
            assert math.isclose(sl["plastic"]["hardening_modulus"], h * sl["youngs_modulus"], rel_tol=1e-5, abs_tol=0.0), p
        else:
            assert "plastic" not in sl, p


def test_try_points_are_candidates_with_their_own_factors_and_yield():
    """`--try 9:core=0.425,skin_yield_strain=0.03` and `--skin-yield-strains 0.045`: IN-9's
    candidates are the grid point at its start factors, then the tried point (core set, the
    other groups from the start), named in State.tried; a tried strain outside 0…1 or a group of
    the other section is refused."""
    cfg, state = Config(pith=True), State()
    names = config.groups(cfg, "B")
    x = {p: [0.1 * p] * len(config.groups(cfg, config.section(p))) for p in range(1, 11)}
    c = fit.candidate_points(cfg, state, x, [0.045], ["9:core=0.425,skin_yield_strain=0.03", "9:skin_particles=0.5"], [9, 10])
    assert [n for n, *_ in c[9]] == ["skin_yield_0p045", "try_1", "try_2"]
    assert [n for n, *_ in c[10]] == ["skin_yield_0p045"] and c[10][0][1] == x[10] and c[10][0][2:] == (0.045, None)
    _, x1, e1, h1 = c[9][1]
    i = names.index("core")
    assert math.isclose(math.exp(x1[i]), 0.425, rel_tol=1e-12) and e1 == 0.03
    assert [v for k, v in enumerate(x1) if k != i] == [0.9] * (len(names) - 1)
    assert h1 is None and c[9][2][2:] == (None, None)  # not given: the start set's
    assert state.tried[9] == {"try_1": "9:core=0.425,skin_yield_strain=0.03", "try_2": "9:skin_particles=0.5"}
    for bad, why in (("9:skin_yield_strain=1.2", "a strain from 0"), ("9:skin_geometry_contact=2", "not a group"),
                     ("4:core=0.5", "not fitted")):
        with pytest.raises(SystemExit, match=why):
            fit.candidate_points(cfg, state, x, [], [bad], [9, 10])


def test_edem_compare_reports_dc_peak_sampled_and_every_step():
    """DC's peak from the recorded samples and from the engine's running maximum, each
    against EDEM's range; the work from `tool_work`."""
    from maizedem import edem_compare
    s = np.linspace(0.0, 0.1, 201)
    f = 1200.0 * np.exp(-((s - 0.02) / 0.005) ** 2)  # sampled peak 1200 N at 20 mm
    run = {"curves": {"tool_displacement": s, "tool_force": f, "tool_work": np.linspace(0.0, 16.5, 201),
                      "peak_force": np.maximum.accumulate(f) * 1.1}}  # between samples it reached 1320 N
    rows = {q: v for q, _, v in edem_compare.extract("DC", run)}
    assert rows["F_peak"] == pytest.approx(1200.0, rel=1e-12)
    assert rows["F_peak_every_step"] == pytest.approx(1320.0, rel=1e-12)
    assert rows["work"] == pytest.approx(16.5, rel=1e-12)
    for q in rows:
        assert ("DC", q) in edem_compare.EDEM_RANGES


def test_edem_compare_runs_dc_with_free_ends_unless_told():
    from maizedem import edem_compare
    specs = {e: s for e, _, s in edem_compare.scenario_specs()}
    assert specs["SC"] == "SC?internode=4&resolution=thesis&set=reference"
    assert specs["TB"] == "TB?internode=4&resolution=thesis&set=reference"
    assert specs["DC"] == "DC?internode=4&resolution=thesis&set=reference&ends=free"
    [(_, _, dc_fixed)] = edem_compare.scenario_specs("DC", "fixed")
    assert dc_fixed.endswith("&ends=fixed")
    with pytest.raises(ValueError, match="free or fixed"):
        edem_compare.scenario_specs("DC", "clamped")
    with pytest.raises(ValueError, match="no EDEM reference"):
        edem_compare.scenario_specs("SC,LC")


def test_edem_compare_runs_each_seed_and_reports_the_spread():
    from maizedem import edem_compare
    specs = edem_compare.scenario_specs("DC,SC", seeds=(0, 3))
    assert [(e, k) for e, k, _ in specs] == [("DC", 0), ("DC", 3), ("SC", 0), ("SC", 3)]
    assert specs[0][2] == "DC?internode=4&resolution=thesis&set=reference&ends=free"  # seed 0 is the default
    assert specs[1][2] == "DC?internode=4&resolution=thesis&set=reference&ends=free&seed=3"
    for bad in ((), (1, 1), (-2,)):
        with pytest.raises(ValueError, match="seeds"):
            edem_compare.scenario_specs("DC", seeds=bad)
    rows = [{"experiment": "DC", "quantity": "work", "ours": v} for v in (16.0, 17.5, 15.2)]
    rows.append({"experiment": "SC", "quantity": "F_kappa_0.75", "ours": 3000.0})
    assert edem_compare.spread(rows) == {("DC", "work"): (15.2, 17.5, 3), ("SC", "F_kappa_0.75"): (3000.0, 3000.0, 1)}
    with pytest.raises(SystemExit):
        edem_compare.main(["--seeds", "0,x", "--fmu", "unused"])


# --- roles (fitted / held out), the split summary, the quasi-static flag (issue 30, items 1 and 5)

def _metric(e, p, q, rel, role=None, qs=None):
    m = {"experiment": e, "internode": p, "quantity": q, "unit": "N", "measured": 100.0, "simulated": 100.0 * (1 + rel),
         "rel_error": rel, "source": "test", "spread": None, "quasi_static": qs}
    if role:
        m["role"] = role
    return m


def test_roles_come_from_each_set_files_fit_declaration():
    coarse = validate.fit_declaration("calibrated-coarse")
    assert coarse["fitted_on"] == ["SC", "LC", "TB", "DC", "EC", "ED"]
    assert coarse["fitted_internodes"] == {"DC": [1, 10]} and coarse["seeds"] == [0, 1, 2]
    role = lambda d, e, p: validate.role_of(_metric(e, p, "x", 0.0), d)  # noqa: E731
    # SC, LC, TB at every internode, DC at IN-1 and IN-10 only, EC and ED fitted; CB never
    assert [role(coarse, e, p) for e, p in [("SC", 4), ("LC", 9), ("TB", 10), ("DC", 1), ("DC", 10), ("EC", 0), ("ED", 0)]] \
        == ["fitted"] * 7
    assert [role(coarse, e, p) for e, p in [("DC", 5), ("CB", 0)]] == ["held_out"] * 2
    # the thesis's calibration: every test but CB (5.4, 7.2), in EDEM, at none of our seeds
    thesis = validate.fit_declaration("calibrated-thesis")
    assert role(thesis, "DC", 5) == "fitted" and role(thesis, "CB", 0) == "held_out" and thesis["seeds"] == []
    # the reference set was not fitted (5.3.1): every metric is held out
    ref = validate.fit_declaration("reference")
    assert ref["fitted_on"] == [] and {role(ref, e, 4) for e in validate.EXPERIMENTS} == {"held_out"}
    assert validate.fitted_seeds("calibrated-coarse") == {0, 1, 2} and validate.fitted_seeds("reference") == set()
    # the calibration writes the same declaration into every set it makes
    written = tomllib.loads("[fit]\n" + "\n".join(setfile.fit_declaration_lines()))["fit"]
    shipped = tomllib.loads((REPO / "data/parameters/calibrated-coarse.toml").read_text())["fit"]
    assert {k: shipped[k] for k in written} == written


def test_a_set_without_the_declaration_is_refused(tmp_path):
    bare = tmp_path / "bare.toml"
    bare.write_text('name = "bare"\n[fit]\nseeds = [0]\n')
    with pytest.raises(validate.MissingFitDeclaration) as err:
        validate.fit_declaration("bare", bare)
    assert str(bare) in str(err.value) and "[fit] fitted_on" in str(err.value)
    (tmp_path / "none.toml").write_text('name = "none"\n')
    with pytest.raises(validate.MissingFitDeclaration, match="none.toml"):
        validate.fit_declaration("none", tmp_path / "none.toml")
    # a declared default: a set fitted on something and no seeds was fitted at seed 0
    (tmp_path / "s.toml").write_text('[fit]\nfitted_on = ["SC"]\nfitted_internodes = { SC = [3] }\n')
    d = validate.fit_declaration("s", tmp_path / "s.toml")
    assert d["seeds"] == [0] and validate.role_of(_metric("SC", 3, "x", 0), d) == "fitted"
    assert validate.role_of(_metric("SC", 4, "x", 0), d) == "held_out"
    (tmp_path / "t.toml").write_text('[fit]\nfitted_on = ["XX"]\n')
    with pytest.raises(ValueError, match="XX"):
        validate.fit_declaration("t", tmp_path / "t.toml")


def test_summary_reports_held_out_and_fitted_apart():
    decl = validate.fit_declaration("calibrated-coarse")
    ms = [_metric("SC", 1, "F", 0.10), _metric("SC", 6, "F", 0.20), _metric("DC", 1, "work", 0.50),
          _metric("DC", 5, "work", 0.05), _metric("CB", 0, "F_max", 0.40), _metric("CB", 0, "DoP", -0.12),
          _metric("TB", 7, "DoP", 0.01, qs={"index": 0.17, "ok": False})]
    for m in ms:
        m["role"] = validate.role_of(m, decl)
    assert [m["role"] for m in ms] == ["fitted", "fitted", "fitted", "held_out", "held_out", "held_out", "fitted"]
    s = validate.summarise(ms, decl, 0)
    assert s["held_out"] == {"n": 3, "within_15pct": 2, "within_30pct": 2}
    assert s["fitted"] == {"n": 4, "within_15pct": 2, "within_30pct": 3}
    assert (s["n"], s["within_15pct"], s["within_30pct"]) == (7, 4, 5)  # the old combined fields
    assert s["seed_used_in_fit"] is True and s["not_quasi_static"] == 1
    assert validate.summarise(ms, decl, 3)["seed_used_in_fit"] is False
    g = validate.summary_by_group(ms)
    assert g["Section A"] == {"n": 3, "within_15pct": 2, "within_30pct": 2,
                              "held_out": {"n": 1, "within_15pct": 1, "within_30pct": 1},
                              "fitted": {"n": 2, "within_15pct": 1, "within_30pct": 1}}
    assert g["EC, ED, CB"]["held_out"] == {"n": 2, "within_15pct": 1, "within_30pct": 1}
    assert g["EC, ED, CB"]["fitted"]["n"] == 0
    head = "\n".join(validate.report_head(type("A", (), {"resolution": "coarse", "set": "calibrated-coarse", "seed": 0}),
                                          s, g, [], 1.0))
    assert head.index("**Held out (validation): 3 metrics, 2 within 15 %, 2 within 30 %**") \
        < head.index("**Fitted (calibration, in-sample): 4 metrics, 2 within 15 %, 3 within 30 %**")
    assert "a seed the set was fitted at" in head and "Not quasi-static: 1 metrics" in head
    row = next(r for r in validate.metric_table(ms) if r.startswith("| TB |"))
    assert "| fitted | 0.170 ⚠ |" in row


def _sc_run(p, index_at_end):
    """A synthetic SC run of internode p: force rising from 0, KE/W rising linearly with the
    travel after the preload, `index_at_end` at κ = 0.75, the run 10 % past it."""
    end = validate.KAPPA_END["SC"] * measured.virtual_diameter_mm(p) * 1e-3
    s = np.linspace(0.0, 1.1 * end + 1e-3, 441)
    f = 1e5 * s  # crosses the 2 N preload at s = 20 µm
    s_pre = s[np.argmax(f >= validate.PRELOAD["SC"])]  # the preload point, a sample (validate.after_preload)
    qs = index_at_end * (s - s_pre) / end
    return {"spec": f"SC?internode={p}", "curves": {"time": s, "tool_displacement": s, "tool_force": f,
                                                   "tool_work": np.cumsum(f) * s[1], "quasi_static_index": qs}}, end


def _preload_point(run):
    c = run["curves"]
    return c["tool_displacement"][np.argmax(c["tool_force"] >= validate.PRELOAD["SC"])]


def test_quasi_static_flag_on_a_synthetic_curve():
    run, end = _sc_run(6, 0.17)
    q = validate.quasi_static("SC", 6, run)
    assert q["ok"] is False and math.isclose(q["index"], 0.17, rel_tol=1e-3)  # read at κ = 0.75, not at the run's end
    assert run["curves"]["quasi_static_index"][-1] > 0.18
    slow, _ = _sc_run(6, 0.04)
    assert q["max_in_window"] == pytest.approx(0.17, rel=2e-2) and q["max_at_mm"] <= end * 1e3  # the rising index peaks at the end
    assert {k: v for k, v in validate.quasi_static("SC", 6, slow).items() if k in ("index", "ok")} \
        == {"index": pytest.approx(0.04, rel=1e-3), "ok": True}
    # a burst early in the window (a break) shows in max_in_window, not in the flag
    burst = {"spec": run["spec"], "curves": dict(slow["curves"])}
    qs = burst["curves"]["quasi_static_index"].copy()
    qs[40] = 0.19
    burst["curves"]["quasi_static_index"] = qs
    b = validate.quasi_static("SC", 6, burst)
    assert b["ok"] is True and b["max_in_window"] == 0.19
    assert b["max_at_mm"] == pytest.approx(1e3 * (burst["curves"]["tool_displacement"][40] - _preload_point(burst)))
    # the limit itself passes
    edge, _ = _sc_run(6, validate.QUASI_STATIC_LIMIT * (1 - 1e-9))
    assert validate.quasi_static("SC", 6, edge)["ok"] is True
    # every metric of the run carries it; the dynamic tests carry none
    ms = validate.compare("SC", 6, run, measured.metrics_table(), validate.fit_declaration("calibrated-coarse"))
    assert {m["quantity"] for m in ms} == {"F_kappa_0.75", "work"}
    assert all(m["quasi_static"] == q and m["role"] == "fitted" and m["spread"] is None for m in ms)
    assert validate.qs_cell(q) == "0.170 ⚠" and validate.qs_cell(validate.quasi_static("SC", 6, slow)) == "0.040"
    dc = {"spec": "DC?internode=1", "curves": dict(run["curves"])}
    assert validate.quasi_static("DC", 1, dc) is None
    # CB reads its whole run (its features do): the last sample
    cb = {"spec": "CB", "curves": dict(run["curves"])}
    assert validate.quasi_static("CB", 0, cb)["index"] == pytest.approx(float(run["curves"]["quasi_static_index"][-1]))


def test_bars_mark_held_out_and_draw_the_measured_spread(tmp_path):
    ms = [_metric("SC", p, "F", 0.1 * p, role="fitted" if p < 3 else "held_out") for p in (1, 2, 3)]
    ms += [dict(_metric("ED", 0, "F_detach", 0.0, role="fitted"), measured=457.3, simulated=460.0,
                spread=measured.spread("ED", "F_detach", 0))]
    validate.bars(tmp_path, ms)
    assert (tmp_path / "per_internode_bars.png").stat().st_size > 10_000
    ed = measured.spread("ED", "F_detach", 0)
    assert ed["lo"] == pytest.approx(457.3 - 58.2) and ed["hi"] == pytest.approx(457.3 + 58.2)
    ec = measured.spread("EC", "bounce_steel_axial", 0)
    assert ec["lo"] == pytest.approx(1000 * 0.30 ** 2) and ec["hi"] == pytest.approx(1000 * 0.38 ** 2)
    assert measured.spread("CB", "F_max", 0)["lo"] == 13.0 and measured.spread("SC", "work", 4) is None


def _cb_run(index_at_end, speed=72.0, drop_to=0.2):
    """A synthetic CB run: the tool at `speed` over the 200 mm stroke, the force rising to a
    peak of 20 N at 120 mm and falling linearly to `drop_to` × 20 N at the end, KE/W rising
    linearly to `index_at_end`."""
    s = np.linspace(0.0, validate.STROKE_CB_M, 401)
    f = np.where(s <= 0.12, 20.0 * s / 0.12, 20.0 * (1 - (1 - drop_to) * (s - 0.12) / (validate.STROKE_CB_M - 0.12)))
    dur = validate.STROKE_CB_M / speed
    return {"spec": "CB?set=calibrated-coarse&resolution=coarse", "duration": dur,
            "curves": {"time": s / speed, "tool_displacement": s, "tool_force": f, "quasi_static_index": index_at_end * s / s[-1]}}


def test_cb_says_whether_it_bent_or_hit_and_reads_phi():
    hit, bend = _cb_run(0.6), _cb_run(0.01, speed=0.5)
    f = validate.features("CB", 0, bend)
    assert f[("F_max", "N")] == pytest.approx(20.0) and f[("DoP", "mm")] == pytest.approx(120.0)
    assert f[("phi_ultimate_over_peak", "1")] == pytest.approx(0.2)
    short = {"spec": bend["spec"], "duration": bend["duration"], "curves": {k: v[:300] for k, v in bend["curves"].items()}}
    assert math.isnan(validate.features("CB", 0, short)[("phi_ultimate_over_peak", "1")])  # no end of stroke, no ultimate
    # φ is a held-out metric with the thesis's range as its spread
    ms = validate.compare("CB", 0, bend, measured.metrics_table(), validate.fit_declaration("calibrated-coarse"))
    phi = next(m for m in ms if m["quantity"] == "phi_ultimate_over_peak")
    assert phi["measured"] == pytest.approx(0.1727) and phi["role"] == "held_out" and phi["spread"]["lo"] == 0.08
    # the regime: an impact above the limit, a bend below, said in report.md
    h, b = validate.cb_regime({("CB", 0): hit}), validate.cb_regime({("CB", 0): bend})
    assert h["regime"] == "impact" and h["speed_m_per_s"] == pytest.approx(72.0) and not validate.quasi_static("CB", 0, hit)["ok"]
    assert b["regime"] == "quasi-static bend" and validate.quasi_static("CB", 0, bend)["regime"] == "quasi-static"
    assert "CB ran as an impact" in validate.cb_regime_words(h) and "quasi-static bend: tool 0.5 m/s" in validate.cb_regime_words(b)
    assert validate.cb_regime({}) is None
    # the default rate's run: KE/W 0.139 at the peak, 0.029 at the end (the work lost to
    # breaking bonds hides the impact there): read at the peak too, it is an impact
    masked = _cb_run(0.029)
    qs = masked["curves"]["quasi_static_index"].copy()
    qs[int(np.argmax(masked["curves"]["tool_force"]))] = 0.139
    masked["curves"]["quasi_static_index"] = qs
    assert validate.quasi_static("CB", 0, masked)["index"] == pytest.approx(0.139)
    assert validate.cb_regime({("CB", 0): masked})["regime"] == "impact"
    # --cb-rate reaches CB's scenario only
    specs = validate.run_specs(["SC", "CB"], [4], "calibrated-coarse", "coarse", cb_rate=400)
    assert [s for _, _, s in specs] == ["SC?internode=4&set=calibrated-coarse&resolution=coarse",
                                         "CB?set=calibrated-coarse&resolution=coarse&rate=400"]
    with pytest.raises(ValueError):
        validate.run_specs(["CB"], [4], "calibrated-coarse", "coarse", cb_rate=0.5)
