"""The fitting: the chord Gauss–Newton step per internode and its Broyden update, the choice
of a stored point, the start points (neighbours, `--start-at`, `--tool-contact-at-reference`)
and the candidates of the no-fit step, and the plant-wide EC restitution and ED strength fits
over real runs."""

import math

import numpy as np
from scipy.optimize import least_squares, root_scalar

from .. import measured
from .config import BOUNDS, GROUP_BOUNDS, LOSS_SCALE, PULL, groups, section
from .runs import run_all, values


def cost(point):
    return sum(math.log(s / m) ** 2 for s, m in point.values() if s > 0 and m > 0)


def neighbour_starts(p, x_start):
    """[(q, x_q)]: the start factors of p's neighbours in the same section (`--neighbour-starts`;
    their groups are p's). A fit that ends in a poor local point is often next to a
    neighbour's good one: the measured features vary smoothly along the stalk."""
    return [(q, x_start[q]) for q in (p - 1, p + 1) if q in x_start and section(q) == section(p) and x_start[q] != x_start[p]]


def within(point, tol):
    """How many of a point's metrics are within `tol` (relative) of the measurement."""
    return sum(abs(s / m - 1) <= tol for s, m in point[1].values())


def point_score(point):
    """'n15/n30 of n' of a point's metrics."""
    return f"{within(point, 0.15)}/{within(point, 0.30)} of {len(point[1])}"


def best_point(points):
    """The point (x, {key: (simulated, measured)}) with the most metrics, then the most within
    30 % (the thesis's acceptance criterion), then within 15 %, then the least squared log
    error. By the error sum alone one metric far off (a TB peak found late on a flat curve,
    DoP +400 %) outweighs several at +100 %: IN-6 at IN-7's factors, 6/8 of 9 within 15/30 %,
    lost to its own point, 2/3 of 9."""
    return min(points, key=lambda h: (-len(h[1]), -within(h, 0.30), -within(h, 0.15), cost(h[1])))


def fit_internode(cfg, p, point, x_point, sens, step=2.0):
    """Least squares in x = ln k for internode p, linearised at the realised `point`
    ({key: (simulated, measured)} at x_point) with sensitivities `sens` ({key: {group: S}});
    a step moves each ln k by at most `step` (a trust region: the model is only locally
    log-linear); the loss is cfg.loss."""
    names = groups(cfg, section(p))
    # A group no sensitivity row has (a start set's tables from before the group existed,
    # `--start-sensitivities`) stays where it is: with no metric to fix it, only the pull
    # would move it, back to the reference.
    free = [j for j, g in enumerate(names) if any(g in row for row in sens.values())]
    keys = [k for k, (sim, meas) in point.items() if sim > 0 and meas > 0 and all(names[j] in sens.get(k, {}) for j in free)]
    if not keys or not free:
        return list(x_point)
    S = np.array([[sens[k][names[j]] for j in free] for k in keys])
    y0 = np.array([math.log(point[k][0]) for k in keys])
    ym = np.array([math.log(point[k][1]) for k in keys])
    x_all = np.array(x_point, dtype=float)
    x0 = x_all[free]

    def resid(x):
        return np.concatenate([y0 + S @ (x - x0) - ym, PULL * x])

    lo = np.maximum([GROUP_BOUNDS.get(names[j], BOUNDS)[0] for j in free], x0 - step)
    hi = np.minimum([GROUP_BOUNDS.get(names[j], BOUNDS)[1] for j in free], x0 + step)
    x_all[free] = least_squares(resid, np.clip(x0, lo + 1e-9, hi - 1e-9), bounds=(lo, hi), loss=cfg.loss, f_scale=LOSS_SCALE).x
    return x_all.tolist()


def broyden(cfg, sens, p, old, new):
    """Rank-one (Broyden) update of internode p's sensitivities from two realised points
    (x, {key: (simulated, measured)}): the secant condition S Δx = Δ ln(metric)."""
    names = groups(cfg, section(p))
    dx = np.array(new[0]) - np.array(old[0])
    n2 = float(dx @ dx)
    if n2 < 1e-12:
        return sens
    out = {k: dict(v) for k, v in sens.items()}
    for k, row in sens.items():
        if k in old[1] and k in new[1] and old[1][k][0] > 0 and new[1][k][0] > 0 and len(row) == len(names):
            s = np.array([row[g] for g in names])
            dy = math.log(new[1][k][0] / old[1][k][0])
            s = s + (dy - s @ dx) * dx / n2
            out[k] = dict(zip(names, s.tolist()))
    return out


def ear_suffix(cfg):
    """The EC / ED scenario option of cfg.ear_body (the reference set's own is per sphere)."""
    return "&ear_restitution=body" if cfg.ear_body else ""


def fit_ec(cfg, fmu_path, workers, cache):
    """Ear–sheet restitution per sheet: least squares over real EC runs (both orientations)."""
    table = measured.metrics_table()
    out = {}
    for sheet in ("steel", "polyethylene"):
        specs = [f"EC?sheet={sheet}&orientation={o}&set=reference{ear_suffix(cfg)}" for o in ("axial", "radial")]
        meas = [table[("EC", f"bounce_{sheet}_{o}", "mm")][0][0] for o in ("axial", "radial")]

        def resid(x, specs=specs, meas=meas, sheet=sheet):
            o = f"interaction.ear.{sheet}.restitution={float(x[0]):.9g}"
            run_all(fmu_path, workers, cache, [(s, o) for s in specs])
            sims = [next(iter(values(cache, s, o).values())) for s in specs]
            return np.log(np.array(sims) / np.array(meas))

        sol = least_squares(resid, [0.5], bounds=([0.05], [0.99]), diff_step=[0.02], xtol=1e-4)
        x = float(f"{sol.x[0]:.4f}")  # the value stored; its residuals are re-asked (cached runs)
        pct = [100 * (math.exp(r) - 1) for r in resid([x])]
        out[sheet] = {"restitution": x, "residuals_pct": dict(zip(("axial", "radial"), pct))}
        print(f"EC {sheet}: restitution {x:.4f}, bounce residuals (axial, radial) {pct[0]:+.2f} %, {pct[1]:+.2f} %", flush=True)
    return out


# The shank's E_B in the ED fit: the thesis's calibration (7.2: E_B^SH = 200 MPa), which it took
# from the shank's deformed shape; the detachment force alone fixes one parameter, S_T. With
# Table 5.5's 400 MPa the deck breaks the wedged bond by bending at 159-187 N for S_T 41-55 MPa
# or lets the ear slip (fits 1-14, the fit_note of that time); at 200 MPa the ear slips out of
# its wedge and the bond breaks stretching the shank, 426 / 477 / 552 N at 33 / 36 / 40 MPa.
ED_SHANK_MODULUS = 200e6
ED_SHANK_SOURCE = "7.2: E_B^SH = 200 MPa (the thesis's calibration of the shank)"


def fit_ed(fmu_path, cache, spec_ed="ED?set=reference", extra="", s_start=40e6):
    """Shank–ear tensile strength S_T against the measured detachment force (the peak the
    testing machine recorded, 100 Hz): a secant on ln F(ln S_T) over real ED runs (at most 5),
    the shank and the shank–ear bond at ED_SHANK_MODULUS, `extra` overrides (the fitted EC
    restitution of a reference-set run) in place, from `s_start` (7.2: 40 MPa). Returns
    {"tensile_strength", "shank_modulus", "force", "log_residual", "runs"} or, when no S_T
    comes within 30 %, {"kept_reference": True, "runs"}."""
    target = measured.MEAS["ED"]["pooled_mean_N"]
    shank = ";".join(f"bond_class.{c}.youngs_modulus={ED_SHANK_MODULUS:.9g}" for c in ("shank", "shank_ear"))
    tried = {}  # S_T → F_detach (the secant re-asks its start point)

    def g(ln_s):
        s_t = math.exp(ln_s)
        if s_t not in tried:
            o = ";".join(x for x in (shank, f"bond_class.shank_ear.tensile_strength={s_t:.9g}", extra) if x)
            run_all(fmu_path, 1, cache, [(spec_ed, o)])
            tried[s_t] = values(cache, spec_ed, o)[("ED", "F_detach", "N")]
            print(f"  ED S_T {s_t / 1e6:.2f} MPa: F_detach {tried[s_t]:.1f} N", flush=True)
        return math.log(tried[s_t] / target)

    x0 = math.log(s_start)
    g0 = g(x0)
    x1 = x0 - g0  # F ∝ S_T as the first guess
    try:
        root_scalar(g, x0=x0, x1=x1, method="secant", xtol=0.005, maxiter=4)
    except (RuntimeError, ValueError, ZeroDivisionError):
        pass
    s_best, f_best = min(tried.items(), key=lambda t: abs(math.log(t[1] / target)))
    runs = [[round(a / 1e6, 3), round(b, 2)] for a, b in sorted(tried.items())]
    if abs(math.log(f_best / target)) > math.log(1.3):
        # No strength brings the detachment force within 30 %: the force is not a smooth
        # function of S_T here (a jump between mechanisms), so keep Table 5.5 and report.
        print(f"  ED: no S_T within 30 % of {target} N (best {f_best:.0f} N); Table 5.5 value kept", flush=True)
        return {"kept_reference": True, "runs": runs}
    print(f"  ED: S_T {s_best / 1e6:.3f} MPa gives {f_best:.1f} N ({100 * (f_best / target - 1):+.1f} %)", flush=True)
    return {"tensile_strength": s_best, "shank_modulus": ED_SHANK_MODULUS, "force": f_best,
            "log_residual": math.log(f_best / target), "runs": runs}


def tool_contact_at_reference(cfg, x_start, fitted):
    """`--tool-contact-at-reference`: ln k of skin_geometry_contact = −ln k of skin_particles
    (within its bounds) for the fitted Section A internodes, so their skin–tool contacts start
    at Table 5.4's E_P while the skin's contacts with itself and the core keep the fitted soft
    one. The fits before started this factor at 1 and halved it for its sensitivity, and saw
    no lever: TB DoP only moves from about ×10 up (docs/calibration.md)."""
    names = groups(cfg, "A")
    i, j = names.index("skin_geometry_contact"), names.index("skin_particles")
    lo, hi = GROUP_BOUNDS["skin_geometry_contact"]
    out = dict(x_start)
    for p in fitted:
        if section(p) == "A":
            x = list(x_start[p])
            x[i] = min(max(-x[j], lo), hi)
            out[p] = x
    return out


def parse_point(cfg, option, spec, x_start, fitted, allow_yield=False):
    """`P:GROUP=K[,GROUP=K…]` of `option` → (p, x, ε, h): internode p's ln k with those group
    factors (its other groups from `x_start`), and with `allow_yield` a `skin_yield_strain=E`
    (0 = elastic) and a `skin_hardening=H` (the hinge's plastic modulus / E_B, > −1; < 0
    softens) among them (each None when not given: the start set's)."""
    p_text, sep, assigns = spec.partition(":")
    try:
        p = int(p_text.strip().removeprefix("IN-"))
    except ValueError:
        p = None
    if not sep or p is None:
        raise SystemExit(f"{option} {spec}: expected P:GROUP=K[,GROUP=K…], e.g. 9:skin_longitudinal=0.07")
    if p not in fitted:
        raise SystemExit(f"{option} {spec}: IN-{p} is not fitted (--internodes)")
    names = groups(cfg, section(p))
    x, eps, h = list(x_start[p]), None, None
    for a in assigns.split(","):
        g, _, k_text = (v.strip() for v in a.partition("="))
        try:
            k = float(k_text)
        except ValueError:
            k = float("nan")
        if allow_yield and g == "skin_yield_strain":
            if not 0.0 <= k < 1.0:
                raise SystemExit(f"{option} {spec}: skin_yield_strain = {k_text!r}: a strain from 0 (elastic) to below 1")
            eps = k
            continue
        if allow_yield and g == "skin_hardening":
            if not -1.0 < k < 1.0:  # H > −E_B (bond/plasticity.rs)
                raise SystemExit(f"{option} {spec}: skin_hardening = {k_text!r}: a plastic modulus / E_B above -1 and below 1")
            h = k
            continue
        if g not in names:
            raise SystemExit(f"{option} {spec}: {g!r} is not a group of Section {section(p)} ({', '.join(names)}"
                             + (", or skin_yield_strain, skin_hardening" if allow_yield else "") + ")")
        lo, hi = GROUP_BOUNDS.get(g, BOUNDS)
        if not (k > 0 and lo <= math.log(k) <= hi):
            raise SystemExit(f"{option} {spec}: {g} = {k_text!r}: a factor must be a number within its bounds "
                             f"{math.exp(lo):.3g}…{math.exp(hi):.3g}")
        x[names.index(g)] = math.log(k)
    return p, x, eps, h


def start_at(cfg, state, x_start, specs, fitted):
    """`--start-at P:GROUP=K,...`: internode P's fit starts with these group factors k (its
    other groups from `x_start`), named in state.start_from. For a start across a jump the
    linearised fit does not cross: IN-9's measured TB collapse needs a brittle longitudinal
    skin (failure strain below the reference's), and the start set's is ductile
    (docs/calibration.md)."""
    out = dict(x_start)
    for spec in specs:
        p, x, *_ = parse_point(cfg, "--start-at", spec, out, fitted)
        if p in state.start_from:
            raise SystemExit(f"--start-at {spec}: IN-{p} has a start already ({state.start_from[p]})")
        out[p] = x
        state.start_from[p] = f"--start-at {spec.strip()}"
    return out


def candidate_points(cfg, state, x_start, yield_grid, tries, fitted):
    """The points a no-fit step runs besides each fitted internode's start: {p: [(name, x, ε, h)]},
    first the `--skin-yield-strains` grid at the start factors (`skin_yield_<ε>`), then p's
    `--try` points in order (`try_<n>`, each text kept in state.tried; ε, h None = the start
    set's yield strain, hardening). A hardening needs a yield strain (given, or the start set's)."""
    out = {p: [(f"skin_yield_{v:g}".replace(".", "p"), x_start[p], v, None) for v in yield_grid] for p in fitted}  # bare TOML keys
    for spec in tries:
        p, x, eps, h = parse_point(cfg, "--try", spec, x_start, fitted, allow_yield=True)
        if h and not (state.yield_strain.get(p) if eps is None else eps):
            raise SystemExit(f"--try {spec}: skin_hardening needs a yield strain (skin_yield_strain=E; IN-{p}'s start is elastic)")
        n = sum(name.startswith("try_") for name, *_ in out[p]) + 1
        out[p].append((f"try_{n}", x, eps, h))
        state.tried.setdefault(p, {})[f"try_{n}"] = spec.strip()
    return out
