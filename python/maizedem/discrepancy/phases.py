"""Phases of a force–displacement curve, detected from the curve itself (no fixed ranges):

- elastic: from the start, the longest initial stretch that one straight line fits within
  ELASTIC_TOL of the curve's largest force (least squares with an intercept);
- peak: the largest force, if the force falls after it by at least PEAK_DROP of it before
  the end (else the curve rises to its end: no peak, post-peak or plateau; its end force is
  the `end` feature);
- post-peak: from the peak to the trough, the first point after which the force falls by
  less than TROUGH_TOL of the peak any more; its feature is the drop from the peak to the
  lowest force after it, over the peak force;
- plateau: from the trough to the end, when that is at least PLATEAU_MIN of the curve's
  points.

The curve is resampled on POINTS equally spaced displacements and smoothed by a centred
moving mean of SMOOTH points first (sampling noise must not make a peak). Post-processing
only: no physics.
"""

import numpy as np

POINTS = 201
SMOOTH = 5
ELASTIC_TOL = 0.03
PEAK_DROP = 0.10
TROUGH_TOL = 0.05
PLATEAU_MIN = 0.10

UNITS = {"curve.elastic_stiffness": "N/m", "curve.peak_force": "N", "curve.peak_displacement": "m",
         "curve.post_peak_drop": "1", "curve.plateau_force": "N", "curve.end_force": "N"}
PHASE_OF = {"curve.elastic_stiffness": "elastic", "curve.peak_force": "peak", "curve.peak_displacement": "peak",
            "curve.post_peak_drop": "post_peak", "curve.plateau_force": "plateau", "curve.end_force": "end"}


def _resample(s, f):
    s, f = np.asarray(s, float), np.asarray(f, float)
    ok = np.isfinite(s) & np.isfinite(f)
    s, f = s[ok], f[ok]
    order = np.argsort(s, kind="stable")
    s, f = s[order], f[order]
    x = np.linspace(s[0], s[-1], POINTS)
    y = np.interp(x, s, f)
    if SMOOTH > 1:
        pad = SMOOTH // 2
        yp = np.concatenate([np.full(pad, y[0]), y, np.full(pad, y[-1])])
        y = np.convolve(yp, np.ones(SMOOTH) / SMOOTH, mode="valid")
    return x, y


def split(s, f):
    """{"x", "y" (the resampled, smoothed curve), "elastic_end", "peak" (index or None),
    "trough" (None), "plateau" (index of its start or None), "f_max"}."""
    x, y = _resample(s, f)
    n = len(x)
    f_max = float(np.max(y))
    i_max = int(np.argmax(y))
    has_peak = i_max < n - 1 and float(np.min(y[i_max:])) <= (1.0 - PEAK_DROP) * f_max
    top = i_max if has_peak else n - 1
    # elastic: the longest initial stretch one line fits within ELASTIC_TOL · f_max
    tol = ELASTIC_TOL * max(f_max, 1e-300)
    elastic_end = min(4, top)
    for j in range(5, top + 2):
        xs, ys = x[:j], y[:j]
        a, b = np.polyfit(xs, ys, 1)
        if np.max(np.abs(ys - (a * xs + b))) > tol:
            break
        elastic_end = j - 1
    out = {"x": x, "y": y, "elastic_end": elastic_end, "peak": i_max if has_peak else None, "trough": None,
           "plateau": None, "f_max": f_max}
    if has_peak:
        t = n - 1
        for k in range(i_max + 1, n):
            if y[k] - np.min(y[k:]) <= TROUGH_TOL * f_max:
                t = k
                break
        out["trough"] = t
        if n - t >= PLATEAU_MIN * n:
            out["plateau"] = t
    return out


def features(s, f):
    """{name: value} of the phase features of one curve (the names of UNITS it has)."""
    p = split(s, f)
    x, y = p["x"], p["y"]
    j = p["elastic_end"] + 1
    out = {"curve.elastic_stiffness": float(np.polyfit(x[:j], y[:j], 1)[0]) if j >= 2 else float("nan")}
    if p["peak"] is None:
        out["curve.end_force"] = float(y[-1])
        return out
    i = p["peak"]
    out["curve.peak_force"] = float(y[i])
    out["curve.peak_displacement"] = float(x[i] - x[0])
    out["curve.post_peak_drop"] = float((y[i] - np.min(y[i:])) / y[i])
    if p["plateau"] is not None:
        out["curve.plateau_force"] = float(np.mean(y[p["plateau"]:]))
    return out
