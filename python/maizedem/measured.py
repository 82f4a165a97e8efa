"""The thesis's measurements (data/measurements.toml) per internode: the quoted means at
p = 1 and p = 10, the printed fits for the rest (SPEC section 5); and the data files the
Python side reads them with (the plant, data/plant.toml; the apparatus, data/apparatus.toml)."""

import math
import pathlib
import tomllib

DATA = pathlib.Path(__file__).resolve().parents[2] / "data"


def load(name):
    with open(DATA / name, "rb") as f:
        return tomllib.load(f)


MEAS = load("measurements.toml")
PLANT = load("plant.toml")
APPARATUS = load("apparatus.toml")


def fit(entry, x):
    """Evaluate a printed fit {form, a, b} at x."""
    a, b = entry.get("a"), entry.get("b")
    form = entry["form"]
    if form == "a*exp(b*x)":
        return a * math.exp(b * x)
    if form == "a*x + b":
        return a * x + b
    if form == "a*ln(x) + b":
        return a * math.log(x) + b
    if form == "a":
        return a
    if form == "a*x^b":
        return a * x ** b
    raise ValueError(f"unknown fit form {form}")


def measured_diameter_mm(p):
    """Internode diameter of the measured average plant (Eq. 4.4/4.5, d_e1 = 28.5 mm)."""
    return PLANT["average_plant"]["derived_from_equations"]["internode_d_mm"][p - 1]


def virtual_diameter_mm(p):
    """Outer diameter of the virtual internode (Table 5.1)."""
    return next(i["d_mm"] for i in PLANT["internode"] if i["p"] == p)


def per_internode(section, fit_key, mean_keys, x="p"):
    """(value, source) for p = 1..10: quoted means at 1 and 10 when given, else the fit."""
    out = {}
    s = MEAS[section]
    f = s[fit_key] if fit_key else None
    for p in range(1, 11):
        key = mean_keys.get(p) if mean_keys else None
        if key is not None:
            sec, k = key
            out[p] = (MEAS[section][sec][k], f"{section} mean p={p} (4.2)")
            continue
        if f is None:
            continue
        xv = p if f["x"] == "p" else measured_diameter_mm(p)
        v = fit(f, xv)
        if v > 0:
            out[p] = (v, f"{f['source']} at {'p' if f['x'] == 'p' else 'd'}={xv:g}")
    return out


def metrics_table():
    """{(experiment, quantity): {p: (measured, source)}} with the unit of each quantity."""
    t = {
        ("SC", "F_kappa_0.75", "N"): per_internode("SC", "F_max_vs_d", None),
        ("SC", "work", "J"): per_internode("SC", "work_vs_d", {1: ("work_means", "W_p1_J"), 10: ("work_means", "W_p10_J")}),
        ("LC", "F_max", "N"): per_internode("LC", "F_max_vs_p", {1: ("means", "F_m_p1_N"), 10: ("means", "F_m_p10_N")}),
        ("LC", "F_constant", "N"): per_internode("LC", "F_constant_vs_p", {1: ("means", "F_c_p1_N"), 10: ("means", "F_c_p10_N")}),
        ("LC", "work", "J"): per_internode("LC", "work_vs_d", {1: ("means", "W_p1_J"), 10: ("means", "W_p10_J")}),
        ("TB", "F_max", "N"): per_internode("TB", "F_max_vs_p", {1: ("means", "F_m_p1_N"), 10: ("means", "F_m_p10_N")}),
        ("TB", "F_ultimate", "N"): per_internode("TB", "F_ultimate_vs_p", {1: ("means", "F_u_p1_N"), 10: ("means", "F_u_p10_N")}),
        ("TB", "work", "J"): per_internode("TB", "work_vs_d", {1: ("means", "W_p1_J"), 10: ("means", "W_p10_J")}),
        # no quoted means: Eq. 4.20 everywhere (7.82 mm at p = 1 … 4.08 mm at p = 10)
        ("TB", "DoP", "mm"): per_internode("TB", "DoP_vs_p", None),
    }
    dc = MEAS["DC"]
    t[("DC", "work", "J")] = {1: (dc["W_p1_J"], "DC mean p=1 (4.2.5)"), 10: (dc["W_p10_J"], "DC mean p=10 (4.2.5)")}
    cb = MEAS["CB"]
    d_e1 = PLANT["average_plant"]["d_e1_N_mm"]
    t[("CB", "F_max", "N")] = {0: (fit(cb["F_max_vs_d_e1"], d_e1), f"Eq. 4.26 at d_e1 = {d_e1} mm")}
    t[("CB", "DoP", "mm")] = {0: (fit(cb["DoP_vs_d_e1"], d_e1), f"Eq. 4.25 at d_e1 = {d_e1} mm")}
    t[("CB", "phi_ultimate_over_peak", "1")] = {0: (cb["results"]["ratio_ultimate_to_peak_mean"], "4.2.4 mean ultimate/peak (n = 20)")}
    t[("ED", "F_detach", "N")] = {0: (MEAS["ED"]["pooled_mean_N"], "4.2.6 pooled mean (n = 20)")}
    ec = MEAS["EC"]
    drop_mm = float(APPARATUS["EC"]["drop_height_mm"])  # H (3.5: a 1 m drop)
    for sheet, key in (("steel", "steel"), ("polyethylene", "PE")):
        for orient in ("axial", "radial"):
            cr = ec[f"{key}_{orient}_mean"]
            t[("EC", f"bounce_{sheet}_{orient}", "mm")] = {0: (drop_mm * cr * cr, f"4.2.6: CR = {cr} (h = CR² H)")}
    return t


def spread(experiment, quantity, p):
    """The measured spread of one metric where data/measurements.toml gives one, as
    {lo, hi, kind}: the 95 % confidence interval of the mean (the thesis's "±", Eq. 3.7) for
    ED and EC (EC's is on the CR, carried to the bounce h = CR² H), the quoted range over the
    20 stalks for CB (4.2.4); None elsewhere. The per-internode SC, LC, TB and DC values have
    none: the thesis prints their CIs only in figures (4.2.1-4.2.5), and the fits' R² is not
    a spread of the measurement."""
    if experiment == "ED" and quantity == "F_detach":
        m, ci = MEAS["ED"]["pooled_mean_N"], MEAS["ED"]["pooled_ci95_N"]
        return {"lo": m - ci, "hi": m + ci, "kind": "95 % CI of the mean (4.2.6, pooled)"}
    if experiment == "EC" and quantity.startswith("bounce_"):
        _, sheet, orient = quantity.split("_")
        key = {"steel": "steel", "polyethylene": "PE"}[sheet]
        cr, ci = MEAS["EC"][f"{key}_{orient}_mean"], MEAS["EC"][f"{key}_{orient}_ci95"]
        h = float(APPARATUS["EC"]["drop_height_mm"])
        return {"lo": h * (cr - ci) ** 2, "hi": h * (cr + ci) ** 2, "kind": "95 % CI of the mean CR (4.2.6), as h = CR² H"}
    if experiment == "CB" and quantity == "phi_ultimate_over_peak":
        lo, hi = MEAS["CB"]["results"]["ratio_range"]
        return {"lo": float(lo), "hi": float(hi), "kind": "range over the 20 stalks (4.2.4)"}
    if experiment == "CB" and quantity in ("F_max", "DoP"):
        lo, hi = MEAS["CB"]["F_max_vs_d_e1"]["quoted_range_N"] if quantity == "F_max" else MEAS["CB"]["DoP_vs_d_e1"]["quoted_range_mm"]
        return {"lo": float(lo), "hi": float(hi), "kind": "range over the 20 stalks (4.2.4)"}
    return None
