"""The columns the study's plots draw: pure functions from solver result objects to dicts of arrays.

No plotting library is imported here: :mod:`freeplay_app.figures` puts these
columns into Bokeh ``ColumnDataSource`` s (the live page updates the data of
its figures in place; the HTML export draws the same figures once), and a
report or a notebook can use them as they are.  ``None`` results give empty
columns of the same names.  Angles are returned in degrees and accelerations
in g; the result objects stay SI.

Column names (the page probes of the benchmark and tests read them):
``time``/``hinge`` (one array per drawn surface), ``time``/``acceleration``,
``hinge_window``/``hinge_rate``, ``acceleration_window``/``jerk``,
``speed``/``amplitude`` (describing function, sweep, current run),
``speed``/``damping`` and ``speed``/``frequency`` (p-k branches, one array per branch).

Display resolution: the run plots' functions take ``max_points``.  ``None``
(the default: the HTML export, the report, a notebook) gives every sample of
the solver; the live page passes :data:`DISPLAY_POINTS` and gets each line
reduced by :func:`display_indices` — a peak-preserving decimation that keeps
every local extremum (while they fit) and the minimum and maximum of every
bucket of samples, so the drawn envelope and every peak value are the
solver's own.  The CSV export and the metrics never go through here.
"""
from __future__ import annotations

import os

import numpy as np

from solver.lco import G0

__all__ = ["TITLE_SIZE", "DISPLAY_POINTS", "display_indices", "COLORS", "MODE_COLORS", "STATUS_COLORS", "SWEEP_CLASSES", "MAX_BRANCHES", "hinge_rate", "acceleration_label",
           "hinge_columns", "acceleration_columns", "hinge_phase_columns", "acceleration_phase_columns",
           "df_branches", "df_columns", "sweep_columns", "current_point_columns", "shown_branches",
           "key_branches", "surface_mode", "flutter_columns", "crossing_columns", "flutter_speeds_text"]

#: the size of every plot title of the page (Bokeh figures and HoloViews plots)
TITLE_SIZE = "10pt"
COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"]
STATUS_COLORS = {"lco-periodic": "#1f77b4", "lco-nonperiodic": "#9467bd", "decays": "#7f7f7f",
                 "diverges": "#d62728", "unresolved": "#ff7f0e", "error": "#000000"}
#: colours of the p-k branches (no orange: the current-airspeed line is orange)
MODE_COLORS = [c for c in COLORS if c != "#ff7f0e"]
#: the sweep's statuses that are drawn, with their legend labels (diverging runs are not drawn)
SWEEP_CLASSES = (("lco-periodic", "time domain: LCO"), ("lco-nonperiodic", "time domain: LCO, non-periodic"),
                 ("decays", "time domain: decays (drawn at 0)"))
#: at most this many p-k branches are drawn when "all modes" is on (those closest to instability)
MAX_BRANCHES = 40
#: a model with at most this many branches shows them all as key branches (the airfoil: 3)
FEW_BRANCHES = 4


#: at most this many points per line of the page's time histories and phase portraits: min and max of a
#: bucket per pixel column of a time-plot frame up to 1,000 px wide (the frame of the page's time plots
#: is about 600 px at 1366×768 and 1,100 px at 1920×1080; the solver writes 3,001 samples per 3 s run)
DISPLAY_POINTS = 2000


def _extrema(y: np.ndarray) -> np.ndarray:
    """Indices of the strict local extrema of ``y`` (sign changes of its slope; on a plateau its last sample)."""
    d = np.sign(np.diff(y))
    nz = np.flatnonzero(d)
    if nz.size < 2:
        return np.zeros(0, int)
    s = d[nz]
    turn = np.flatnonzero(s[1:] != s[:-1])          # slope changes sign between nz[turn] and nz[turn + 1]
    return nz[turn + 1]


def _bucket_extremes(y: np.ndarray, n_buckets: int) -> np.ndarray:
    """Indices of the minimum and maximum of each of ``n_buckets`` contiguous buckets of ``y[1:-1]``."""
    inner = y[1:-1]
    n = inner.size
    if n == 0 or n_buckets < 1:
        return np.zeros(0, int)
    w = -(-n // n_buckets)                          # samples per bucket (the last one may be shorter)
    rows = -(-n // w)
    hi = np.full(rows * w, -np.inf)
    lo = np.full(rows * w, np.inf)
    finite = np.isfinite(inner)
    hi[:n] = np.where(finite, inner, -np.inf)
    lo[:n] = np.where(finite, inner, np.inf)
    base = np.arange(rows) * w + 1
    idx = np.concatenate([base + hi.reshape(rows, w).argmax(axis=1), base + lo.reshape(rows, w).argmin(axis=1)])
    return idx[idx < n + 1]


def display_indices(ys, max_points: int | None) -> np.ndarray:
    """Sample indices to draw of one line (or a phase portrait: both coordinates) at display resolution.

    Parameters
    ----------
    ys : sequence of numpy.ndarray
        The line's coordinates sampled at the same instants (time history: its values; phase
        portrait: both coordinates), each of length ``n``.
    max_points : int or None
        At most this many indices are returned (at least 16); ``None`` or ``n <= max_points``: all.

    Returns
    -------
    numpy.ndarray
        Increasing indices: the first and last sample, every strict local extremum of each coordinate
        when they fit in half the budget (an LCO has a few per period; a noisy line may not), and the
        minimum and maximum of each coordinate over each of equal buckets filling the rest, so the
        decimated line has the original's value at each kept instant and the same extreme over every
        bucket.
    """
    ys = [np.asarray(y, dtype=float) for y in ys]
    n = ys[0].size if ys else 0
    if max_points is None or n <= max_points:
        return np.arange(n)
    max_points = max(int(max_points), 16)
    ext = np.unique(np.concatenate([_extrema(y) for y in ys]))
    if ext.size > (max_points - 2) // 2:
        ext = np.zeros(0, int)                     # too many to keep all: the buckets' extremes only
    n_buckets = (max_points - 2 - ext.size) // (2 * len(ys))
    keep = [np.array([0, n - 1]), ext] + [_bucket_extremes(y, n_buckets) for y in ys]
    return np.unique(np.concatenate(keep))


def _deg(x):
    return np.rad2deg(np.asarray(x, dtype=float))


def _window(lco):
    t = lco.result.t
    m = lco.metrics
    return (t >= m.window_start_s - 1e-12) & (t <= m.window_end_s + 1e-12)


def hinge_rate(lco) -> np.ndarray:
    """(n_el, nt) hinge rotation rates dδ/dt [rad/s] from the state's modal velocities."""
    res = lco.result
    ss = res.state_space
    rows = np.array([ss.state_row(e.hinge_row, derivative=1) for e in ss.model.elements]).reshape(-1, ss.n_states)
    return rows @ res.x


def _acc_components(lco):
    """Names, labels and (n_c, nt) accelerations [g] of the criterion outputs."""
    if lco is None or not lco.acceleration_outputs:
        return [], [], np.zeros((0, 0))
    names = list(lco.acceleration_outputs)
    labels = []
    for nm in names:
        try:
            o = lco.model.output(nm)
            labels.append((o.label or nm).split(" (")[0])
        except KeyError:
            labels.append(nm)
    return names, labels, lco.acceleration() / G0


def acceleration_label(lco, short: bool = False) -> str:
    """Label of the acceleration: which output it is (e.g. "plunge acceleration").

    For the airfoil, which has no pilot seat, the long form says so.
    """
    _, labels, _ = _acc_components(lco)
    if not labels:
        return "acceleration"
    text = " & ".join(labels)
    stem = os.path.commonprefix(labels)
    if len(labels) > 1 and stem.endswith(" "):      # "pilot-seat acceleration x, y, z"
        text = stem + ", ".join(lab[len(stem):] for lab in labels)
    if not short and lco.model.meta.get("kind") == "airfoil":
        text += " (the airfoil has no pilot seat)"
    return text


# ------------------------------------------------------------------ run plots
def _line(t, y, max_points):
    """(t, y) of one line at display resolution (:func:`display_indices`)."""
    i = display_indices([y], max_points)
    return (t, y) if i.size == len(y) else (t[i], y[i])


def hinge_columns(lco, elements=None, max_points: int | None = None) -> dict:
    """Hinge rotation δ(t) [deg] of ``elements`` (default every element of the run), one array each.

    Also: ``band`` (low, high) of the studied element's free band ±δ0 about its centre [deg] and
    ``window`` (start, end) of the converged window [s] (None without a run).  ``max_points``: at
    most this many points per line (:func:`display_indices`; None: every sample).
    """
    if lco is None:
        return {"time": [], "hinge": [], "name": [], "color": [], "band": None, "window": None}
    res = lco.result
    names = list(elements or res.element_names)
    cols = {"time": [], "hinge": [], "name": [], "color": []}
    for i, nm in enumerate(res.element_names):
        if nm in names:
            t, y = _line(np.asarray(res.t, float), _deg(res.hinge[i]), max_points)
            cols["time"].append(t)
            cols["hinge"].append(y)
            cols["color"].append(COLORS[len(cols["name"]) % len(COLORS)])
            cols["name"].append(nm)
    el = lco.model.element(lco.element)
    d0, c0 = float(_deg(el.freeplay_rad)), float(_deg(el.gap_center_rad))
    m = lco.metrics
    return {**cols, "band": (c0 - d0, c0 + d0), "window": (float(m.window_start_s), float(m.window_end_s))}


def acceleration_columns(lco, max_points: int | None = None) -> dict:
    """Acceleration a(t) [g] of each criterion output, with ``rms_g`` (None: not defined) and ``limit_g``;
    ``max_points`` as in :func:`hinge_columns`."""
    names, labels, acc = _acc_components(lco)
    if lco is None or acc.size == 0:
        return {"time": [], "acceleration": [], "name": [], "color": [], "rms_g": None,
                "limit_g": None if lco is None else lco.acceleration_limit_g}
    t = np.asarray(lco.result.t, float)
    lines = [_line(t, acc[i], max_points) for i in range(acc.shape[0])]
    return {"time": [x for x, _ in lines], "acceleration": [y for _, y in lines],
            "name": labels, "color": [COLORS[(i + 2) % len(COLORS)] for i in range(acc.shape[0])],
            "rms_g": lco.metrics.acceleration_rms_g, "limit_g": lco.acceleration_limit_g}


def _portrait(x, y, max_points):
    """Both coordinates of a phase portrait at display resolution (the extremes of either kept)."""
    i = display_indices([x, y], max_points)
    return (x, y) if i.size == len(x) else (x[i], y[i])


def hinge_phase_columns(lco, max_points: int | None = None) -> dict:
    """δ vs dδ/dt [deg, deg/s] of the metrics element over the converged window, and its δ0 [deg];
    ``max_points`` as in :func:`hinge_columns`."""
    if lco is None:
        return {"hinge_window": np.zeros(0), "hinge_rate": np.zeros(0), "freeplay_deg": None}
    i = lco.result.element_names.index(lco.element)
    w = _window(lco)
    x, y = _portrait(_deg(lco.result.hinge[i][w]), _deg(hinge_rate(lco)[i][w]), max_points)
    return {"hinge_window": x, "hinge_rate": y,
            "freeplay_deg": float(_deg(lco.model.element(lco.element).freeplay_rad))}


def acceleration_phase_columns(lco, max_points: int | None = None) -> dict:
    """a vs da/dt [g, g/s] of the first acceleration output over the converged window; ``max_points`` as
    in :func:`hinge_columns`."""
    _, labels, acc = _acc_components(lco)
    if lco is None or acc.size == 0:
        return {"acceleration_window": np.zeros(0), "jerk": np.zeros(0), "label": labels[0] if labels else None}
    t = lco.result.t
    a = acc[0]
    jerk = np.gradient(a, t) if t.size > 1 else np.zeros_like(a)
    w = _window(lco)
    x, y = _portrait(a[w], jerk[w], max_points)
    return {"acceleration_window": x, "jerk": y, "label": labels[0]}


# ------------------------------------------------------------------ describing function overlay
def df_branches(curve, max_frequency_jump: float = 0.2) -> dict:
    """Group describing-function points into branches for drawing.

    Points of the same stability at neighbouring speeds of the grid are joined
    when their frequencies differ by less than ``max_frequency_jump``
    (relative).  Returns ``{"stable": [(speeds, amps_deg), ...], "unstable": [...]}``.
    """
    out = {"stable": [], "unstable": []}
    if curve is None or not curve.points:
        return out
    grid = np.unique([p.speed_m_s for p in curve.points])
    index = {v: i for i, v in enumerate(grid)}
    for stable in (True, False):
        pts = sorted((p for p in curve.points if p.stable == stable), key=lambda p: p.speed_m_s)
        branches: list[list] = []
        for p in pts:
            best, best_df = None, np.inf
            for b in branches:
                q = b[-1]
                if index[p.speed_m_s] - index[q.speed_m_s] != 1:
                    continue
                df = abs(p.frequency_hz - q.frequency_hz) / max(abs(q.frequency_hz), 1e-9)
                if df < max_frequency_jump and df < best_df:
                    best, best_df = b, df
            if best is None:
                branches.append([p])
            else:
                best.append(p)
        out["stable" if stable else "unstable"] = [
            (np.array([p.speed_m_s for p in b]), _deg([p.amplitude_rad for p in b])) for b in branches]
    return out


def _joined(branches):
    """One (x, y) pair with NaN between branches (a line glyph breaks at NaN)."""
    xs, ys = [], []
    for v, a in branches:
        if v.size == 1:   # an isolated point: a short tick so it shows
            v = np.array([v[0] - 0.05, v[0] + 0.05])
            a = np.array([a[0], a[0]])
        xs += [v, [np.nan]]
        ys += [a, [np.nan]]
    if not xs:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(xs[:-1]), np.concatenate(ys[:-1])


def df_columns(curve) -> dict:
    """``{"stable": {speed, amplitude}, "unstable": {...}}``: the branches [m/s, deg] joined with NaN gaps."""
    br = df_branches(curve)
    out = {}
    for key in ("stable", "unstable"):
        x, y = _joined(br[key])
        out[key] = {"speed": x, "amplitude": y}
    return out


def sweep_columns(sweep) -> dict:
    """Time-domain sweep points drawn on the overlay (diverging and failed runs left out; decays at 0)."""
    labels = dict(SWEEP_CLASSES)
    pts = [p for p in (sweep or []) if p.status in labels and np.isfinite(p.amplitude_rad)]
    return {"speed": np.array([p.speed_m_s for p in pts], float),
            "amplitude": np.array([0.0 if p.status == "decays" else float(np.rad2deg(p.amplitude_rad))
                                   for p in pts], float),
            "frequency": np.array([p.frequency_hz for p in pts], float),
            "status": [labels[p.status] for p in pts], "color": [STATUS_COLORS[p.status] for p in pts]}


def current_point_columns(lco) -> dict:
    """The current run on the overlay (0 if it decays, nothing if it diverges)."""
    if lco is None or lco.metrics.status == "diverges":
        return {"speed": np.zeros(0), "amplitude": np.zeros(0)}
    amp = 0.0 if lco.metrics.status == "decays" else float(np.rad2deg(lco.metrics.amplitude_rad))
    return {"speed": np.array([lco.speed_m_s]), "amplitude": np.array([amp])}


# ------------------------------------------------------------------ flutter
def shown_branches(study, n_max: int = MAX_BRANCHES) -> list[int]:
    """Indices of at most ``n_max`` p-k branches: all of them, or those with the largest damping
    (the ones that flutter or come closest) in the model's order."""
    pk = study.pk
    n = len(pk.mode_labels)
    if n <= n_max:
        return list(range(n))
    g = np.where(np.isfinite(pk.damping_g), pk.damping_g, -np.inf).max(axis=1)
    return sorted(int(i) for i in np.argsort(-g)[:n_max])


def surface_mode(study, model=None) -> int | None:
    """The branch of the control surface's own mode: the model's mode with the largest hinge rotation of
    the surface that ``study`` frees (:class:`~freeplay_app.core.jobs.MatchedFlutterStudy` ``surface``);
    None if the study names no surface, the model is not given or its branches are not the model's modes."""
    surface = getattr(study, "surface", None)
    if study is None or model is None or surface is None:
        return None
    groups = model.meta.get("surface_groups") or {}
    names = groups.get(surface, [surface])
    rows = [np.abs(np.asarray(e.hinge_row, float)) for e in model.elements if e.name in names]
    if not rows:
        return None
    j = int(np.argmax(np.sum(rows, axis=0)))
    # the p-k branches start from the model's modes, in its order (labels "mode 5 (32.9 Hz in vacuo)")
    return j if len(study.pk.mode_labels) == len(model.mode_names) else None


def key_branches(nominal, free, model=None) -> list[int]:
    """The branches that matter on V-g/V-f: those whose damping crosses zero upwards (flutter onset) at
    nominal and at zero hinge stiffness, the surface's own mode (:func:`surface_mode`); without any
    onset, the branch that comes closest to instability in each.  A model with at most
    ``FEW_BRANCHES`` branches: all of them."""
    ref = nominal if nominal is not None else free
    if ref is None:
        return []
    n = len(ref.pk.mode_labels)
    if n <= FEW_BRANCHES:
        return list(range(n))
    keep = set()
    for st in (nominal, free):
        if st is None:
            continue
        onsets = [c.mode for c in st.pk.crossings if c.onset]
        if onsets:
            keep.update(int(j) for j in onsets)
        else:
            g = np.where(np.isfinite(st.pk.damping_g), st.pk.damping_g, -np.inf).max(axis=1)
            keep.add(int(np.argmax(g)))
    j = surface_mode(free, model)
    if j is not None:
        keep.add(j)
    return sorted(j for j in keep if j < n)


def flutter_columns(study, which: str, branches) -> dict:
    """p-k branches ``branches`` of ``study``: ``speed`` [m/s] and ``damping`` (``which="g"``) or
    ``frequency`` [Hz] (``which="f"``), one array per branch, with ``mode`` labels and a colour by position in ``branches`` (pass the same list for the nominal
    and the zero-stiffness study: a mode keeps its colour)."""
    y_name = "damping" if which == "g" else "frequency"
    if study is None:
        return {"speed": [], y_name: [], "mode": [], "color": []}
    pk = study.pk
    y = pk.damping_g if which == "g" else pk.frequency_hz
    js = [j for j in branches if j < len(pk.mode_labels)]
    return {"speed": [np.asarray(pk.speeds_m_s, float)] * len(js), y_name: [np.asarray(y[j], float) for j in js],
            "mode": [str(pk.mode_labels[j]) for j in js], "color": [MODE_COLORS[k % len(MODE_COLORS)] for k in range(len(js))]}


def crossing_columns(study, which: str) -> dict:
    """Flutter onsets (damping crossing zero upwards): ``speed`` and 0 (V-g) or the frequency (V-f)."""
    y_name = "damping" if which == "g" else "frequency"
    rows = [] if study is None else [c for c in study.pk.crossings if c.onset]
    return {"speed": np.array([c.speed_m_s for c in rows], float),
            y_name: np.array([0.0 if which == "g" else c.frequency_hz for c in rows], float),
            "mode": [str(study.pk.mode_labels[c.mode]) for c in rows]}


def flutter_speeds_text(nominal, free) -> str:
    """"flutter 23.9 m/s at nominal hinge stiffness, 7.1 m/s at zero" (for titles and headers)."""
    fmt = lambda st: "none in range" if (st is None or st.flutter is None) else f"{st.flutter.speed_m_s:.1f} m/s"  # noqa: E731
    return f"flutter {fmt(nominal)} at nominal hinge stiffness, {fmt(free)} at zero"
