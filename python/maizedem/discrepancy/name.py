"""Name the missing effect: for each candidate, fit its parameters together with the base
factors on the fitted experiments' features (the linear surrogate of signatures.py, bounded
least squares), then rank by BIC = χ² + k ln N (k: the base factors + the effect's
parameters, at least 1 for an effect: the switch is a choice too; N: the fitted features),
with AIC beside it. Weights w_c ∝ exp(−ΔBIC_c / 2); evidence against the best by ΔBIC
(Kass & Raftery 1995: < 2 not worth more than a bare mention, 2–6 positive, 6–10 strong,
> 10 very strong). The answer is "none" unless the best candidate beats "none" by at least
THRESHOLD (ΔBIC ≥ 6: strong evidence; fixed before any run, not tuned).

A feature's residual is (ŷ − mean) / σ with σ² = spread² / n (the measured mean's variance)
+ (model_noise · ŷ_base)² (the model's own seed scatter, an assumed fraction, stated in the
report)."""

import math

import numpy as np
from scipy.optimize import least_squares

THRESHOLD = 6.0


def evidence(d):
    return "—" if d == 0 else "weak" if d < 2 else "positive" if d < 6 else "strong" if d < 10 else "very strong"


def rows(ds, sig, role):
    """[(exp, i, feature)] of `role` whose base value was simulated."""
    out = []
    for exp in ds.by_role(role):
        y0 = sig[exp.id]["y0"]
        for i, f in enumerate(exp.features):
            if y0[i] is not None and math.isfinite(y0[i]):
                out.append((exp, i, f))
    return out


def predictor(reg, sig, cand, rws):
    """(theta0, bounds, names, f(theta) → ŷ) of candidate `cand` on rows `rws`."""
    eff = reg.effect(cand)
    fac = [f.name for f in reg.base_factors]
    prm = list(eff.parameters)
    names = fac + [f"{cand}.{p.name}" for p in prm]
    th0 = [0.0] * len(fac) + [p.to_theta(p.nominal) for p in prm]
    lo = [f.theta_bounds[0] for f in reg.base_factors] + [p.theta_bounds[0] for p in prm]
    hi = [f.theta_bounds[1] for f in reg.base_factors] + [p.theta_bounds[1] for p in prm]
    y0 = np.array([sig[e.id]["y0"][i] for e, i, _ in rws], float)
    nz = lambda v: 0.0 if v is None or not math.isfinite(v) else v  # noqa: E731
    J = np.array([[nz(sig[e.id]["J"][g][i]) for g in fac] for e, i, _ in rws], float).reshape(len(rws), len(fac))
    if cand != "none":
        D = np.array([nz(sig[e.id]["delta"][cand][i]) if cand in sig[e.id]["delta"] else 0.0 for e, i, _ in rws], float)
        P = np.array([[nz(sig[e.id]["P"][cand][p.name][i]) if cand in sig[e.id]["P"] else 0.0 for p in prm] for e, i, _ in rws],
                     float).reshape(len(rws), len(prm))
    else:
        D, P = np.zeros(len(rws)), np.zeros((len(rws), 0))
    nom = np.array([p.to_theta(p.nominal) for p in prm], float)

    def f(theta):
        theta = np.asarray(theta, float)
        return y0 + J @ theta[:len(fac)] + D + P @ (theta[len(fac):] - nom)

    return np.array(th0), (np.array(lo), np.array(hi)), names, f, y0


def sigma(rws, y0, model_noise):
    return np.array([math.sqrt(f.spread ** 2 / f.n + (model_noise * y) ** 2) for (_, _, f), y in zip(rws, y0)])


def fit(reg, sig, cand, rws, model_noise):
    th0, bounds, names, f, y0 = predictor(reg, sig, cand, rws)
    m = np.array([ft.mean for _, _, ft in rws])
    s = sigma(rws, y0, model_noise)
    res = least_squares(lambda t: (f(t) - m) / s, th0, bounds=bounds, method="trf") if len(th0) else None
    th = res.x if res is not None else th0
    chi2 = float(np.sum(((f(th) - m) / s) ** 2))
    eff = reg.effect(cand)
    k = len(reg.base_factors) + (max(1, eff.n_params) if cand != "none" else 0)
    n = len(rws)
    params = {nm: (reg.effect(cand).parameters[j - len(reg.base_factors)].from_theta(t) if j >= len(reg.base_factors) else math.exp(t))
              for j, (nm, t) in enumerate(zip(names, th))}
    return {"candidate": cand, "theta": th.tolist(), "params": params, "chi2": chi2, "k": k, "n": n,
            "bic": chi2 + k * math.log(max(n, 1)), "aic": chi2 + 2 * k, "n_effect_params": eff.n_params}


def rank(reg, sig, ds, model_noise=0.05, candidates=None):
    """{"fits": [..] best first (with weight, delta_bic, evidence), "named", "delta_vs_none",
    "threshold", "n"}."""
    rws = rows(ds, sig, "fitted")
    names = [e.name for e in reg.effects if candidates is None or e.name in candidates or e.name == "none"]
    # a candidate that applies to no fitted feature cannot be told from none: left out
    usable = [c for c in names if c == "none" or any(c in sig[e.id]["delta"] for e, _, _ in rws)]
    fits = sorted((fit(reg, sig, c, rws, model_noise) for c in usable), key=lambda r: r["bic"])
    best = fits[0]["bic"]
    w = np.array([math.exp(-(r["bic"] - best) / 2) for r in fits])
    w /= w.sum()
    for r, wi in zip(fits, w):
        r["weight"] = float(wi)
        r["delta_bic"] = r["bic"] - best
        r["evidence_against"] = evidence(r["delta_bic"])
    none = next(r for r in fits if r["candidate"] == "none")
    top = next((r for r in fits if r["candidate"] != "none"), None)
    d = none["bic"] - top["bic"] if top else 0.0
    named = top["candidate"] if top and d >= THRESHOLD else "none"
    return {"fits": fits, "named": named, "delta_bic_none_minus_best": d, "threshold": THRESHOLD, "n": len(rws),
            "left_out": [c for c in names if c not in usable], "model_noise": model_noise}


def predict(reg, sig, fitres, rws):
    """ŷ of a fit (rank's entry) on rows `rws` (e.g. the held-out ones)."""
    _, _, _, f, _ = predictor(reg, sig, fitres["candidate"], rws)
    return f(np.array(fitres["theta"]))


def gap(rws, y):
    """RMS of (ŷ − mean) / spread over rows: the gap in specimen standard deviations."""
    if not rws:
        return float("nan")
    z = [(v - f.mean) / f.spread for (_, _, f), v in zip(rws, y)]
    return float(math.sqrt(sum(x * x for x in z) / len(z)))


def control_of(reg, result):
    """The wrong effect with as many parameters as the named one: the worst-ranked such
    candidate (by BIC) other than the named one; None when there is none."""
    named = result["named"]
    if named == "none":
        return None
    k = reg.effect(named).n_params
    same = [r for r in result["fits"] if r["candidate"] not in ("none", named) and reg.effect(r["candidate"]).n_params == k]
    return same[-1] if same else None
