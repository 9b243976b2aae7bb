"""Chapter 4 figures: the adaptive (piezo-laminated) diamond wing — its section, its zero-gain stiffness and
frequencies, proportional and velocity feedback sweeps, and impulse responses under the control laws including
LQR. Each ``fig_*`` takes the shared :class:`~jaxbeam.figures.context.Context` and returns ``(Figure, caption)``."""

from __future__ import annotations

import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from jaxbeam.cases.examples import DIAMOND
from jaxbeam.figures.chapter3 import freq_vs_angle, frequency_vs_angle_axes, stiffness_figure

#: the sweeps' gains: K_p dimensionless (V/V), K_v in s
KP = np.linspace(0.0, 200.0, 81)
KV = np.linspace(0.0, 0.5, 101)
#: the selected ply angles (deg), lengths (m) and slenderness ratios R = L / width of the gain figures
ANGLES = (0.0, 30.0, 45.0, 90.0)
LENGTHS = (1.5, DIAMOND["length"], 2.5, 3.0)
SLENDERNESS = (6.0, 8.0, 10.0, 12.0)
#: gains of the impulse-response comparison (Fig 4.12)
KP_RESPONSE, KV_RESPONSE = 50.0, 0.05
#: LQR weights grid of Fig 4.14 (the thesis's values)
WEIGHTS = (0.0, 0.1, 1.0, 10.0, 100.0)
ETA = 1.0
LAW_COLORS = {"none": "C0", "proportional": "C1", "velocity": "C2", "lqr": "C3"}


def _deg(theta):
    return f"θ = {theta:g}°"


# --- Fig 4.3: the section ----------------------------------------------------------------------------------


def _stack(ctx, theta=0.0):
    """(ply thicknesses (m), kind per ply: 'host'/'flap'/'chord') of a diamond wall with its piezo plies."""
    from jaxbeam.cases.examples import diamond_wing
    from jaxbeam.structure.piezo import adaptive_walls

    walls, index = adaptive_walls(diamond_wing(theta), ctx.layout)
    t = np.asarray(walls[0].thicknesses)
    kinds = ["host"] * len(t)
    for ch, i in index[0].items():
        kinds[i] = ch
    return t, kinds


PLY_COLORS = {"host": ("0.80", "0.65"), "flap": ("C1", "C1"), "chord": ("C2", "C2")}


def _bands(p0, p1, n_edges):
    """Quadrilaterals of the plies of a straight wall p0 → p1 between offsets n_edges along the outward normal."""
    d = (p1 - p0) / np.linalg.norm(p1 - p0)
    normal = np.array([d[1], -d[0]])  # outward for a counter-clockwise contour
    return [np.array([p0 + a * normal, p1 + a * normal, p1 + b * normal, p0 + b * normal])
            for a, b in zip(n_edges[:-1], n_edges[1:])]


def fig_4_3(ctx):
    from jaxbeam.structure.section import diamond_points

    t, kinds = _stack(ctx)
    H = t.sum()
    edges = -H / 2 + np.concatenate([[0.0], np.cumsum(t)])
    pts = np.asarray(diamond_points(DIAMOND["width"], DIAMOND["depth"]))
    colors = []
    host_k = 0
    for k in kinds:
        if k == "host":
            colors.append(PLY_COLORS["host"][host_k % 2])
            host_k += 1
        else:
            colors.append(PLY_COLORS[k][0])
    fig = Figure(figsize=(11.0, 5.2), layout="constrained")
    ax, az = fig.subplots(1, 2, gridspec_kw=dict(width_ratios=[1.15, 1.0]))
    polys, fc = [], []
    for w in range(4):
        p0, p1 = pts[w], pts[(w + 1) % 4]
        b = _bands(p0, p1, edges)
        polys += b
        fc += colors
    ax.add_collection(PolyCollection(polys, facecolors=fc, edgecolors="none"))
    closed = np.vstack([pts, pts[:1]])
    ax.plot(closed[:, 0], closed[:, 1], "k--", lw=0.8, label="mid-line (contour s, counter-clockwise)")
    ax.plot([0], [0], "k+", ms=10, label="pole / centroid (x = y = 0)")
    sign = {0: ("+", "+"), 1: ("+", "−"), 2: ("−", "−"), 3: ("−", "+")}
    for w in range(4):
        mid = 0.5 * (pts[w] + pts[(w + 1) % 4])
        out = mid * 1.78
        fl, ch = sign[w]
        ax.text(out[0], out[1], f"wall {w}\nflap σx = {fl}1\nchord σy = {ch}1", ha="center", va="center", fontsize=8)
    ax.set_aspect("equal")
    lim = 0.21
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("x, chordwise (m)")
    ax.set_ylabel("y, flapwise (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize=7.5)
    ax.set_title("Diamond section to scale (walls with host and piezo plies)", fontsize=10)
    # close-up of one wall, to scale, in mm
    span = 12.0
    rects = [np.array([[0, a], [span, a], [span, b], [0, b]]) * [1, 1e3] for a, b in zip(edges[:-1], edges[1:])]
    az.add_collection(PolyCollection(rects, facecolors=colors, edgecolors="k", linewidths=0.4))
    az.plot([0, span], [0, 0], "k--", lw=0.8, label="mid-line n = 0")
    lay_f, lay_c = ctx.layout.layer("flap"), ctx.layout.layer("chord")
    host_no = 0
    for k, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        if kinds[k] == "host":
            host_no += 1
            text = f"host ply {host_no}: graphite-epoxy, θ, {1e3 * (b - a):.3g} mm"
        elif kinds[k] == "flap":
            text = f"PZT-4 flap layer {1e3 * float(lay_f.thickness):.3g} mm: σx = sign(y), senses/actuates θx(L)"
        else:
            text = f"PZT-4 chord layer {1e3 * float(lay_c.thickness):.3g} mm: σy = sign(x), senses/actuates θy(L)"
        az.text(0.3, 1e3 * 0.5 * (a + b), text, va="center", fontsize=7.5)
    az.set_xlim(0, span)
    az.set_ylim(1e3 * edges[0] - 0.3, 1e3 * edges[-1] + 0.3)
    az.set_xlabel("s along a wall (mm)")
    az.set_ylabel("n, through the thickness, outward (mm)")
    az.legend(loc="lower right", fontsize=7.5)
    az.set_title("Wall stack, inner (bottom) to outer (top), to scale", fontsize=10)
    fig.suptitle("Fig 4.3: adaptive diamond wing, default piezo layout (both channels on all four walls)")
    cap = (
        "The adaptive diamond wing's cross-section (sec. 3.4 geometry, mid-line corners (±0.127, 0), (0, ±0.127) m) "
        "with its piezo layers, drawn to scale from the library's `adaptive_walls` stack. Each wall carries the host "
        f"[θ]6 graphite-epoxy laminate ({1e3 * DIAMOND['thickness']:g} mm, six plies) and, on its outer face, a "
        f"{1e3 * float(lay_f.thickness):g} mm PZT-4 flap-channel layer and a {1e3 * float(lay_c.thickness):g} mm PZT-4 "
        "chord-channel layer (chord outermost), both full span (jaxbeam's default diamond layout, "
        "`default_layout(\"diamond-wing\")`); the polygon stays the mid-line of the combined wall. The electrode "
        "polarities σx = sign(y) (flap) and σy = sign(x) (chord) give each wall's signs. **Ambiguity:** the thesis "
        "says its Fig 4.3 shows the embedded layers but captions it \"variation of stiffness quantities\" and does "
        "not state the layout fully (SPEC §10: a single 1 mm layer driven by both channels would double the "
        "per-channel C11 of this two-layer layout; see Fig 4.11)."
    )
    return fig, cap


def fig_4_4(ctx):
    s = ctx.angle_sweep("diamond", piezo=True)
    h = ctx.angle_sweep("diamond")
    fig = stiffness_figure(s, "Adaptive diamond (host + piezo plies): stiffness quantities vs ply angle")
    d22 = np.max(np.abs(s.a[:, 1, 1] / s.a[:, 2, 2] - 1))
    d44 = np.max(np.abs(s.a[:, 3, 3] / s.a[:, 4, 4] - 1))
    up0 = s.a[0, 1, 1] / h.a[0, 1, 1] - 1
    up90 = s.a[-1, 1, 1] / h.a[-1, 1, 1] - 1
    cap = (
        "Stiffness quantities a_ij of the adaptive diamond wing — the host [θ]6 walls plus the two 0.5 mm PZT-4 plies "
        "of Fig 4.3 as plies of the wall laminate — against ply angle (0-90°, 1° steps), panels by unit as in Fig 3.3. "
        "Thesis trend \"transverse and lateral bending and shear quantities have the same value\": reproduced, "
        f"max |a22/a33 − 1| = {d22:.1e} and max |a44/a55 − 1| = {d44:.1e}. The piezo plies raise the bending "
        f"stiffness a22 by {100 * up0:.1f} % at 0° and {100 * up90:.1f} % at 90° over the bare host of Fig 3.7."
    )
    return fig, cap


def fig_4_5(ctx):
    s = ctx.angle_sweep("diamond", piezo=True)
    h = ctx.angle_sweep("diamond")
    fig = Figure(figsize=(8.0, 4.8), layout="constrained")
    ax = fig.add_subplot()
    f = freq_vs_angle(ax, s)
    hf = h.first("flapwise", 2)
    for k in range(2):
        ax.plot(h.angles, hf[:, k], ":", color="0.35", lw=1.2,
                label="host alone, no piezo (Fig 3.8)" if k == 0 else None)
    frequency_vs_angle_axes(ax)
    ax.legend(loc="upper left", fontsize=9, title="flapwise: wide pale, chordwise: dashed on top", title_fontsize=8)
    ax.set_title("Adaptive diamond wing, zero feedback gain: first two bending frequencies")
    d = np.nanmax(np.abs(f["chordwise"] / f["flapwise"] - 1))
    ch = f["flapwise"] / hf - 1
    cap = (
        "First two flapwise (wide pale) and chordwise (dashed) bending frequencies of the adaptive diamond wing "
        f"(default piezo layout of Fig 4.3, K_p = K_v = 0) against ply angle, n_terms = {ctx.n_terms}; dotted grey: "
        "the bare host of Fig 3.8. Thesis trend \"the first and second transverse bending frequencies equal the "
        f"lateral ones\": reproduced, max |ω_chord/ω_flap − 1| = {d:.1e}. The layers' mass and stiffness shift the "
        f"frequencies by {100 * np.min(ch[:, 0]):+.1f} … {100 * np.max(ch[:, 0]):+.1f} % (1st) and "
        f"{100 * np.min(ch[:, 1]):+.1f} … {100 * np.max(ch[:, 1]):+.1f} % (2nd) against the host, the thesis's "
        "\"piezoelectric layers shift the mass and stiffness matrices, even in the absence of gain\"."
    )
    return fig, cap


# --- gain sweeps -------------------------------------------------------------------------------------------


def _tracked_lines(ax, tr, color, label, quantity="frequency", lw=1.8):
    """Plot the tracked columns of a sweep: flapwise wide pale, chordwise dashed; returns {label: column}."""
    sw = tr.sweep
    cols = {}
    for j, lab in enumerate(tr.labels):
        y = sw.damped_frequencies[:, j] if quantity == "frequency" else sw.damping[:, j]
        style = dict(lw=4.0, alpha=0.45) if lab.startswith("flapwise") else dict(ls="--", lw=lw)
        ax.plot(sw.gains, y, color=color, **style)
        cols[lab] = y
    ax.plot([], [], color=color, lw=2.5, label=label)  # one legend entry per design
    return cols


def _style_legend(ax, title, loc="best", extra=()):
    handles, labels = ax.get_legend_handles_labels()
    handles += [Line2D([], [], color="k", lw=4.0, alpha=0.45), Line2D([], [], color="k", ls="--", lw=1.8)]
    labels += ["1st flapwise mode", "1st chordwise mode"]
    for h, lab in extra:
        handles.append(h)
        labels.append(lab)
    ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8.5, title=title,
              title_fontsize=8.5)


def _kp_figure(ctx, designs, title, legend_title):
    fig = Figure(figsize=(10.0, 5.0), layout="constrained")
    ax = fig.add_subplot()
    rows = []
    for k, (label, design) in enumerate(designs):
        tr = ctx.sweep("kp", KP, **design)
        cols = _tracked_lines(ax, tr, f"C{k}", label)
        ax.axhline(tr.z[0], color=f"C{k}", ls=":", lw=1.0)
        rows.append((label, tr, cols))
    ax.set_xlabel("proportional gain K_p (V/V, dimensionless)")
    ax.set_ylabel("first natural frequency ω_d (rad/s)")
    ax.grid(True, alpha=0.3)
    _style_legend(ax, legend_title, loc="lower right",
                  extra=[(Line2D([], [], color="k", ls=":", lw=1.0), "K_p → ∞ limit z1 (tip rotation clamped)")])
    ax.set_title(title, fontsize=11)
    return fig, rows


def _rise(rows):
    parts = []
    for label, tr, cols in rows:
        w0 = tr.open_loop[0]
        rel = [cols[lab][-1] / cols[lab][0] - 1 for lab in tr.labels]
        parts.append(f"{label}: ω1 = {w0:.4g} → {max(cols[lab][-1] for lab in tr.labels):.4g} rad/s "
                     f"(+{100 * min(rel):.1f} … +{100 * max(rel):.1f} %; z1 = {tr.z[0]:.4g} rad/s)")
    return "; ".join(parts)


def _c_text(rows):
    return ", ".join(f"{label}: {tr.c[0]:.4g}/{tr.c[1]:.4g}" for label, tr, _ in rows)


def _divergence_60(ctx):
    """Positive K_p at which the 60° diamond (C11, C22 < 0) diverges, and its C."""
    from jaxbeam.control.closed_loop import tip_flexibility

    s = ctx.structure(60.0)
    c = np.asarray(s.c)
    G = np.asarray(tip_flexibility(s))
    r = np.sqrt(np.abs(c))
    return float(1.0 / np.max(np.linalg.eigvalsh(r[:, None] * G * r[None, :]))), c


def fig_4_6(ctx):
    designs = [(_deg(a), dict(theta=a)) for a in ANGLES]
    fig, rows = _kp_figure(ctx, designs, "Adaptive diamond: first natural frequencies vs K_p, selected ply angles",
                           "ply angle θ (L = 2.032 m)")
    up = all(np.all(np.diff(cols[lab]) > -1e-9) for _, tr, cols in rows for lab in tr.labels)
    kdiv, c60 = _divergence_60(ctx)
    cap = (
        "Damped frequency of the first flapwise (wide pale) and first chordwise (dashed) modes of the adaptive "
        f"diamond wing (L = {DIAMOND['length']} m, default layout) against the proportional gain K_p = 0-200 "
        f"(dimensionless, V/V; the same on both channels; {len(KP)} gains), θ = {', '.join(f'{a:g}' for a in ANGLES)}°, "
        "modes tracked by eigenvector continuity (`gain_sweep`), labelled by `mode_labels`; dotted: the K_p → ∞ "
        "limit z1 (tip rotation clamped, `clamped_tip_rotation_frequencies`). The thesis's K_p range is not stated. "
        f"Thesis trend \"K_p raises ω\": reproduced at these angles ({'monotonic' if up else 'NOT monotonic'}): "
        + _rise(rows) + f". C11/C22 (N m/rad): {_c_text(rows)}; the flap/chord pair splits slightly because "
        "the two stacked layers sit at different radii. Not shown: for θ ≈ 50-76° the printed sensor law makes C11 "
        f"negative (θ = 60°: C11 = {c60[0]:.4g} N m/rad, docs/theory.md §5) and K_p > 0 softens the wing, which "
        f"diverges at K_p = {kdiv:.3g}."
    )
    return fig, cap


def fig_4_7(ctx):
    designs = [(f"L = {L:g} m", dict(length=L)) for L in LENGTHS]
    fig, rows = _kp_figure(ctx, designs, "Adaptive diamond: first natural frequencies vs K_p, selected lengths (θ = 0°)",
                           "length L (θ = 0°)")
    cap = (
        "First flapwise (wide pale) and chordwise (dashed) damped frequencies of the adaptive diamond wing at θ = 0° "
        f"against K_p = 0-200 for L = {', '.join(f'{L:g}' for L in LENGTHS)} m (the thesis's 2.032 m among them; "
        "the thesis does not list its lengths), section and layout as Fig 4.6; dotted: z1. The thesis states no "
        "trend beyond K_p raising ω; jaxbeam: " + _rise(rows) + ". The relative rise at K_p = 200 hardly depends on "
        "L although C11 ∝ 1/L (the sensor's capacitance grows with the span): the tip's rotational flexibility grows "
        f"with L in step. C11/C22 (N m/rad): {_c_text(rows)}."
    )
    return fig, cap


def fig_4_8(ctx):
    L, depth = DIAMOND["length"], DIAMOND["depth"]
    designs = [(f"R = {R:g} (width {L / R:.3g} m)", dict(width=L / R)) for R in SLENDERNESS]
    fig, rows = _kp_figure(ctx, designs,
                           "Adaptive diamond: first natural frequencies vs K_p, selected slenderness ratios (θ = 0°)",
                           f"R = L / width (L = {L} m, depth {depth} m)")
    parts = []
    for label, tr, cols in rows:
        fl = [lab for lab in tr.labels if lab.startswith("flap")]
        chd = [lab for lab in tr.labels if lab.startswith("chord")]
        if fl and chd:
            parts.append(f"{label.split(' (')[0]}: flap {cols[fl[0]][0]:.4g} → {cols[fl[0]][-1]:.4g}, chord "
                         f"{cols[chd[0]][0]:.4g} → {cols[chd[0]][-1]:.4g} rad/s")
    cap = (
        "First flapwise (wide pale) and chordwise (dashed) damped frequencies of the adaptive diamond wing at θ = 0° "
        "against K_p = 0-200 for slenderness ratios R = " + ", ".join(f"{R:g}" for R in SLENDERNESS) + ". "
        "**Ambiguity:** the thesis does not define R, only that depth is kept constant; since Fig 4.7 already varies "
        f"the length, R is taken here as **R = L / width (chord)** with L = {L} m and the depth {depth} m fixed, so "
        f"the width is L/R (the thesis's wing is R = {L / DIAMOND['width']:g}); the diamond becomes a rhombus and its "
        "flap/chord pair separates. Dotted: z1 (the lowest clamped-tip-rotation frequency). Trend (K_p raises ω): "
        "reproduced for every R — " + "; ".join(parts) + ". A slenderer (narrower) wing has a lower chordwise "
        "frequency, the flapwise one moves little (the depth is fixed)."
    )
    return fig, cap


def _kv_rows(ctx, designs):
    return [(label, ctx.sweep("kv", KV, **design)) for label, design in designs]


def _kv_frequency_figure(ctx, designs, title, legend_title):
    fig = Figure(figsize=(10.0, 5.0), layout="constrained")
    ax = fig.add_subplot()
    rows = []
    for k, (label, tr) in enumerate(_kv_rows(ctx, designs)):
        cols = _tracked_lines(ax, tr, f"C{k}", label)
        rows.append((label, tr, cols))
    ax.set_xlabel("velocity feedback gain K_v (s)")
    ax.set_ylabel("first damped frequency ω_d (rad/s)")
    ax.grid(True, alpha=0.3)
    _style_legend(ax, legend_title, loc="center right")
    ax.set_title(title, fontsize=11)
    return fig, rows


def fig_4_9(ctx):
    designs = [(_deg(a), dict(theta=a)) for a in ANGLES]
    fig, rows = _kv_frequency_figure(ctx, designs,
                                     "Adaptive diamond: first damped frequencies vs K_v, selected ply angles",
                                     "ply angle θ (L = 2.032 m)")
    cap = (
        "Damped frequency Im λ of the first flapwise (wide pale) and chordwise (dashed) modes of the adaptive diamond "
        f"against the velocity gain K_v = 0-0.5 s ({len(KV)} gains, both channels), θ = "
        f"{', '.join(f'{a:g}' for a in ANGLES)}°, tracked along the sweep. Thesis trend \"as K_v increases the "
        "natural frequencies get higher\": reproduced over the range — " + _rise(rows).replace("z1", "K_v → ∞ limit z1")
        + ". " + _dip(rows)
    )
    return fig, cap


def _dip(rows):
    """Where a damped-frequency curve first falls below its zero-gain value (damping lowers Im λ) before rising."""
    dips = []
    for label, _tr, cols in rows:
        y = min(cols.values(), key=lambda v: v.min())
        if y.min() < y[0] * (1 - 1e-6):
            dips.append(f"{label} dips to {y.min():.4g} rad/s ({100 * (y.min() / y[0] - 1):+.2g} %) at "
                        f"K_v = {KV[int(np.argmin(y))]:.3g} s")
    if not dips:
        return "No curve falls below its zero-gain value."
    return ("Where the damping is large Im λ falls below ω1 before rising toward z1: " + "; ".join(dips) + ".")


def fig_4_10(ctx):
    designs = [(f"L = {L:g} m", dict(length=L)) for L in LENGTHS]
    fig, rows = _kv_frequency_figure(ctx, designs,
                                     "Adaptive diamond: first damped frequencies vs K_v, selected lengths (θ = 0°)",
                                     "length L (θ = 0°)")
    cap = (
        "Damped frequency of the first flapwise (wide pale) and chordwise (dashed) modes of the adaptive diamond at "
        f"θ = 0° against K_v = 0-0.5 s for L = {', '.join(f'{L:g}' for L in LENGTHS)} m (the thesis's lengths are "
        "not stated). The thesis states no trend of its own for this figure; jaxbeam: " + _rise(rows) + "."
    )
    return fig, cap


def fig_4_11(ctx):
    designs = [(_deg(a), dict(theta=a)) for a in ANGLES]
    fig = Figure(figsize=(10.0, 5.4), layout="constrained")
    ax = fig.add_subplot()
    parts = []
    peaks0 = None
    for k, (label, tr) in enumerate(_kv_rows(ctx, designs)):
        cols = _tracked_lines(ax, tr, f"C{k}", label, quantity="damping")
        for lab in tr.labels:
            i = int(np.nanargmax(cols[lab]))
            if lab.startswith("flap"):
                xi_est = (tr.z[0] - tr.open_loop[0]) / (2 * tr.open_loop[0])
                if i == len(tr.sweep.gains) - 1:
                    parts.append(f"{label}: no peak below K_v = {KV[-1]:g} s (ξ1 = {cols[lab][i]:.3f} there and "
                                 f"rising; estimate of the peak (z1 − ω1)/(2ω1) = {xi_est:.3f})")
                    continue
                ax.plot(tr.sweep.gains[i], cols[lab][i], "v", color=f"C{k}", ms=7)
                parts.append(f"{label}: peak ξ1 = {cols[lab][i]:.3f} at K_v = {tr.sweep.gains[i]:.3g} s "
                             f"(estimate (z1 − ω1)/(2ω1) = {xi_est:.3f})")
                if peaks0 is None:
                    peaks0 = (tr.sweep.gains[i], cols[lab][i])
    ax.axvline(0.05, color="0.4", ls="-.", lw=1.0)
    ax.text(0.052, 0.02, "thesis's peak, K_v ≈ 0.05 s", rotation=90, fontsize=8, color="0.3", va="bottom")
    # the layout that reproduces the thesis's peak: one 1 mm ply per wall serving both channels ([piezo.both])
    from jaxbeam.cases.examples import diamond_wing
    from jaxbeam.control.closed_loop import gain_sweep
    from jaxbeam.structure.assembled import assemble_structure
    from jaxbeam.structure.piezo import piezo_layer, piezo_layout

    both = assemble_structure(diamond_wing(0.0), piezo_layout([piezo_layer("both", 1e-3)]), discretisation=ctx.disc)
    xi_both = gain_sweep(both, "kv", KV, n_track=1).damping[:, 0]
    j = int(np.nanargmax(xi_both))
    ax.plot(KV, xi_both, color="k", lw=1.6)
    ax.plot(KV[j], xi_both[j], "v", color="k", ms=7)
    ax.set_xlabel("velocity feedback gain K_v (s)")
    ax.set_ylabel("first-mode damping factor ξ = −Re λ / |λ|")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    _style_legend(ax, "ply angle θ (L = 2.032 m), default layout", loc="upper right",
                  extra=[(Line2D([], [], color="k", lw=1.6), "θ = 0°, one 1 mm ply, both channels"),
                         (Line2D([], [], color="k", marker="v", ls="none"), "peak of the 1st flapwise mode")])
    ax.set_title("Adaptive diamond: first damping factors vs K_v, selected ply angles", fontsize=11)
    cap = (
        "Damping factor ξ = −Re λ/|λ| (eq 4.45) of the first flapwise (wide pale) and chordwise (dashed) modes of the "
        f"adaptive diamond against K_v = 0-0.5 s, θ = {', '.join(f'{a:g}' for a in ANGLES)}°, tracked along the "
        "sweep; triangles mark each angle's flapwise peak. ξ is zero at K_v = 0, peaks and falls again as the tip "
        "damper locks the tip rotation (docs/theory.md §5): " + "; ".join(parts) + ". "
        f"**Thesis trend \"first-mode damping peaks near K_v ≈ 0.05 s\"**: with jaxbeam's default layout (two "
        f"stacked 0.5 mm layers, one per channel) the θ = 0° peak is at K_v = {peaks0[0]:.3g} s, about twice the "
        "thesis's value. The black curve is the same 1 mm of PZT-4 as one ply per wall whose electrodes serve both "
        "channels (`[piezo.both]`, docs/theory.md §5.2): the same M and K, each C doubled, so the same curve at "
        f"half the gain — its peak ξ1 = {xi_both[j]:.3f} at K_v = {KV[j]:.3g} s on this grid (0.0484 s refined, "
        "`jaxbeam validate`) reproduces the thesis's ≈ 0.05 s. The layout is the thesis's ambiguity; the default "
        "is kept because every other command and the main job use it."
    )
    return fig, cap


# --- impulse responses -------------------------------------------------------------------------------------


def _response(ctx, law, *, kp=0.0, kv=0.0, alpha=1.0, beta=1.0, eta=ETA):
    from jaxbeam.control.closed_loop import gains
    from jaxbeam.control.lqr import lqr_weights
    from jaxbeam.control.response import impulse_response

    key = ("response", law, kp, kv, alpha, beta, eta)

    def make():
        s = ctx.structure(0.0)
        w = lqr_weights(alpha, beta, eta) if law == "lqr" and alpha + beta > 0 else None
        if law == "lqr" and w is None:  # Z = 0: the optimal control is u = 0
            return _response(ctx, "none")
        if law != "lqr":  # undamped or lightly damped high modes: sample finely (in chunks) so higher modes do not alias
            t = ctx.t_fine
            parts = [impulse_response(s, tc, law=law, g=gains(kp=kp, kv=kv)) for tc in np.split(t, len(t) // len(ctx.t))]
            f = np.concatenate([np.asarray(r.tip_deflection) for r in parts])
            e = np.concatenate([np.asarray(r.energy) for r in parts])
            return t, f, e
        r = impulse_response(s, ctx.t, law=law, g=gains(kp=kp, kv=kv), weights=w)
        return ctx.t, np.asarray(r.tip_deflection), np.asarray(r.energy)

    return ctx._cached(key, make)


def _settle(t, f, frac=0.05):
    """Last time |f| exceeds ``frac`` of its peak (s): the time to decay below 5 % of the peak."""
    a = np.abs(f)
    idx = np.flatnonzero(a > frac * a.max())
    return float(t[idx[-1]]) if idx.size else 0.0


def lowest_mode(eigenvalues):
    """(ξ, ω_d) of the closed loop's lowest mode: the eigenvalue of smallest |λ| (rad/s), ξ = −Re λ/|λ| — 1 when
    that root is real (the pair is critically damped or overdamped), where the library's ``damping`` (oscillatory
    modes first) would report the next oscillatory mode instead."""
    lam = np.asarray(eigenvalues)
    lam = lam[np.isfinite(lam)]
    lam = lam[lam.imag >= -1e-9 * np.abs(lam)]
    k = int(np.argmin(np.abs(lam)))
    return float(-lam[k].real / abs(lam[k])), float(max(lam[k].imag, 0.0))


def _lqr_xi(ctx, alpha, beta, eta=ETA):
    return lowest_mode(_lqr_result(ctx, alpha, beta, eta).closed_loop_eigenvalues)[0]


def _lqr_result(ctx, alpha, beta, eta=ETA):
    from jaxbeam.control.lqr import controllable_structure, lqr, lqr_weights

    s = ctx.structure(0.0)
    st = ctx._cached(("ctrl",), lambda: controllable_structure(s))
    return ctx._cached(("lqr", alpha, beta, eta),
                       lambda: lqr(s, lqr_weights(alpha, beta, eta), n_modes=4, structure=st))


def _xi1(ctx, law, kp=0.0, kv=0.0):
    from jaxbeam.control.closed_loop import closed_loop, gains

    s = ctx.structure(0.0)
    g = gains(kp=kp if law == "proportional" else 0.0, kv=kv if law == "velocity" else 0.0)
    cl = closed_loop(s, g, n_modes=2)  # the library's selection: oscillatory modes first (a tip damper adds real roots)
    xi, wd = float(np.asarray(cl.damping)[0]), float(np.asarray(cl.damped_frequencies)[0])
    return (0.0 if abs(xi) < 1e-9 else xi), wd


def fig_4_12(ctx):
    t = ctx.t
    laws = [("none", "no control", {}), ("proportional", f"proportional, K_p = {KP_RESPONSE:g}", dict(kp=KP_RESPONSE)),
            ("velocity", f"velocity, K_v = {KV_RESPONSE:g} s", dict(kv=KV_RESPONSE)),
            ("lqr", f"LQR, α = β = 1, η = {ETA:g}", dict(alpha=1.0, beta=1.0))]
    fig = Figure(figsize=(9.0, 6.4), layout="constrained")
    ax, ae = fig.subplots(2, 1, sharex=True, gridspec_kw=dict(height_ratios=[1.6, 1.0]))
    info = []
    for law, label, kw in laws:
        tt, f, e = _response(ctx, law, **kw)
        ax.plot(tt, 1e3 * f, color=LAW_COLORS[law], lw=0.9 if law != "lqr" else 1.4, label=label)
        ae.semilogy(tt, np.maximum(e, 1e-30), color=LAW_COLORS[law], lw=1.3, label=label)
        if law == "lqr":
            xi = _lqr_xi(ctx, 1.0, 1.0)
        else:
            xi = _xi1(ctx, law, **kw)[0]
        info.append((label, np.abs(f).max(), e[-1] / e[0], _settle(tt, f), xi))
    ax.set_ylabel("tip flapwise deflection v0(L, t) (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), fontsize=8.5, ncols=4)
    ae.set_ylabel("mechanical energy (J)")
    ae.set_xlabel("time t (s)")
    ae.grid(True, alpha=0.3, which="both")
    fig.suptitle("Adaptive diamond, θ = 0°: response to a unit flapwise tip impulse (1 N s) under four control laws",
                 fontsize=11)
    cap = (
        "Tip flapwise deflection (mm) and mechanical energy (J) of the adaptive diamond wing (θ = 0°, L = 2.032 m, "
        "default layout) after a unit flapwise tip impulse (1 N s), by the complex eigensystem "
        f"(`impulse_response`, t = 0-{t[-1]:g} s, {len(t)} samples): no control, proportional feedback "
        f"K_p = {KP_RESPONSE:g}, velocity feedback K_v = {KV_RESPONSE:g} s (the thesis's Fig 4.13 optimum), and LQR "
        f"with α = β = 1, η = {ETA:g} (eqs 4.70-4.76; the thesis does not give its gains or weights). Colours follow "
        "the thesis (velocity green, LQR red). Thesis trends: uncontrolled harmonic, proportional lowers the "
        "amplitude but stays harmonic, velocity and LQR damp — all reproduced: "
        + "; ".join(f"{lab}: peak {1e3 * pk:.3g} mm, E(end)/E(0) = {er:.3g}, first-mode ξ = {xi:.3g}, below 5 % of the "
                    f"peak after {ts:.3g} s" for lab, pk, er, ts, xi in info)
        + " (undamped: never within the window). The fine ripple on the two undamped curves is the higher bending "
        "and shear modes, which an ideal impulse excites and nothing damps (undamped responses sampled every "
        f"{1e6 * (ctx.t_fine[1] - ctx.t_fine[0]):.0f} µs)."
    )
    return fig, cap


def fig_4_13(ctx):
    t = ctx.t
    values = (0.01, 0.05, 0.1, 0.5)
    fig = Figure(figsize=(9.0, 5.0), layout="constrained")
    ax = fig.add_subplot()
    info = []
    for k, kv in enumerate(values):
        t, f, _ = _response(ctx, "velocity", kv=kv)
        ax.plot(t, 1e3 * f, color=f"C{k}", lw=1.3, label=f"K_v = {kv:g} s")
        xi, wd = _xi1(ctx, "velocity", kv=kv)
        info.append((kv, np.abs(f).max(), _settle(t, f), xi, wd))
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("tip flapwise deflection v0(L, t) (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=9, title="velocity feedback gain", title_fontsize=8.5)
    ax.set_title("Adaptive diamond, θ = 0°: unit tip impulse under velocity feedback", fontsize=11)
    best = max(info, key=lambda r: r[3])
    cap = (
        "Tip flapwise deflection after a unit flapwise tip impulse (1 N s) of the adaptive diamond wing (θ = 0°, "
        f"default layout) under velocity feedback K_v = {', '.join(f'{v:g}' for v in values)} s. Per gain, peak, time "
        "to fall below 5 % of the peak, first-mode damping factor and damped frequency: "
        + "; ".join(f"K_v = {kv:g} s: {1e3 * pk:.3g} mm, {ts:.3g} s, ξ1 = {xi:.3f}, ω_d1 = {wd:.4g} rad/s"
                    for kv, pk, ts, xi, wd in info)
        + f". Thesis trend \"K_v = 0.05 s damps most, larger K_v less\": with the default layout the most damped of "
        f"these is K_v = {best[0]:g} s (the ξ1 peak is near 0.095 s, Fig 4.11); with the single 1 mm layer (C "
        "doubled) the curve for K_v here is the curve for K_v/2, which puts the best of them at 0.05 s as the thesis "
        "says. \"Higher K_v gives higher frequency and lower amplitude\": reproduced (ω_d1 and the peak above)."
    )
    return fig, cap


def fig_4_14(ctx):
    n = len(WEIGHTS)
    fig = Figure(figsize=(13.0, 11.0), layout="constrained")
    axes = fig.subplots(n, n, sharex=True, sharey=True)
    peak, settle, xi = np.zeros((n, n)), np.zeros((n, n)), np.full((n, n), np.nan)
    for i, beta in enumerate(WEIGHTS):  # rows: β increases downward
        for j, alpha in enumerate(WEIGHTS):  # columns: α increases to the right
            ax = axes[i, j]
            tt, f, _ = _response(ctx, "lqr", alpha=alpha, beta=beta)
            zero = alpha == 0.0 and beta == 0.0
            ax.plot(tt, 1e3 * f, color="C0" if zero else "C3", lw=0.8 if zero else 1.0)
            peak[i, j], settle[i, j] = np.abs(f).max(), _settle(tt, f)
            if not zero:
                xi[i, j] = _lqr_xi(ctx, alpha, beta)
            if not zero:
                ax.text(0.97, 0.95, f"ξ1 = {xi[i, j]:.2f}", transform=ax.transAxes, ha="right", va="top",
                        fontsize=7.5, bbox=dict(facecolor="white", alpha=0.8, lw=0))
            ax.set_title("α = β = 0: Z = 0 ⇒ u = 0, no control" if zero else f"α = {alpha:g}, β = {beta:g}",
                         fontsize=8.5)
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelsize=7.5)
            if i == n - 1:
                ax.set_xlabel("t (s)", fontsize=8.5)
            if j == 0:
                ax.set_ylabel("v0(L, t) (mm)", fontsize=8.5)
    fig.suptitle(f"LQR (η = {ETA:g}), θ = 0°: tip response to a unit flapwise impulse — α grows to the right "
                 "(strain-energy weight), β downward (kinetic-energy weight)", fontsize=11)
    j1 = WEIGHTS.index(1.0)
    cap = (
        "Tip flapwise deflection (mm) after a unit flapwise tip impulse (1 N s) of the adaptive diamond (θ = 0°, "
        f"default layout, both channels) under LQR control (eqs 4.70-4.76, Z = diag(αK, βM), R = η FᵀK⁻¹F, "
        f"η = {ETA:g}) for α, β ∈ {{{', '.join(f'{w:g}' for w in WEIGHTS)}}}: α grows left to right, β top to bottom, "
        "as in the thesis; every panel shares the axes; each panel gives the first-mode damping factor ξ1 of the LQR "
        "closed loop. **Ambiguity:** α = β = 0 violates α + β > 0; with Z = 0 the cost is ∫uᵀRu only and its minimum is "
        "u = 0, so that panel shows the uncontrolled response. The thesis does not give η; 1 is used. Thesis trends: "
        "\"as α increases, amplitudes decrease\": reproduced — peak at β = 1 for α = "
        + ", ".join(f"{a:g}: {1e3 * peak[j1, j]:.3g} mm" for j, a in enumerate(WEIGHTS))
        + "; \"as β increases the damping time decreases, but from β = 10 to 100 it increases again (overdamped)\": "
        "reproduced — time to fall below 5 % of the peak at α = 1 for β = "
        + ", ".join(f"{b:g}: {settle[i, j1]:.3g} s" for i, b in enumerate(WEIGHTS))
        + ", with ξ1 = " + ", ".join(f"{xi[i, j1]:.2f}" for i in range(n))
        + " (ξ1 = 1: the first pair has become two real, overdamped roots)."
    )
    return fig, cap


def fig_4_15(ctx):
    betas = np.logspace(-2, 3, 41)
    xi1 = np.array([_lqr_xi(ctx, 1.0, float(b)) for b in betas])
    crit = float(betas[np.argmax(xi1 >= 1.0 - 1e-9)]) if np.any(xi1 >= 1.0 - 1e-9) else None
    fig = Figure(figsize=(11.0, 5.4), layout="constrained")
    ax, ar = fig.subplots(1, 2, gridspec_kw=dict(width_ratios=[1.0, 1.3]))
    ax.semilogx(betas, xi1, "o-", ms=3, color="C3", label="lowest closed-loop mode, ξ1 (1: real roots)")
    ax.axhline(1.0, color="k", ls=":", lw=1.0, label="critical damping ξ = 1")
    ax.set_xlabel("kinetic-energy weight β (dimensionless), α = 1")
    ax.set_ylabel("damping factor ξ = −Re λ / |λ|")
    ax.set_ylim(0, 1.08)
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(loc="center left", fontsize=8.5)
    ax.set_title("LQR closed-loop damping vs β", fontsize=10)
    cases = [("none", None, "no control: undamped (ξ = 0)")]
    chosen = [0.1, 1.0] + ([crit] if crit else []) + [100.0]
    for b in chosen:
        x = _lqr_xi(ctx, 1.0, b)
        kind = "overdamped" if (x >= 1.0 - 1e-9 and b > (crit or np.inf)) else (
            "≈ critically damped" if b == crit else "underdamped")
        cases.append(("lqr", b, f"LQR β = {b:.3g}: {kind} (ξ1 = {x:.2f})"))
    info = []
    for k, (law, b, label) in enumerate(cases):
        tt, f, _ = _response(ctx, law) if law == "none" else _response(ctx, "lqr", alpha=1.0, beta=b)
        ar.plot(tt, 1e3 * f, lw=0.7 if law == "none" else 1.6, color="0.6" if law == "none" else f"C{k}", label=label,
                zorder=1 if law == "none" else 2)
        info.append((label, _settle(tt, f)))
    ar.set_xlim(0, 0.2)
    ar.set_xlabel("time t (s)")
    ar.set_ylabel("tip flapwise deflection v0(L, t) (mm)")
    ar.grid(True, alpha=0.3)
    ar.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), fontsize=8.5, ncols=2)
    ar.set_title("Unit flapwise tip impulse (1 N s), θ = 0°", fontsize=10)
    fig.suptitle(f"Damping characteristics of the LQR-controlled adaptive diamond (α = 1, η = {ETA:g})", fontsize=11)
    cap = (
        "The thesis illustrates undamped, underdamped, critically damped and overdamped responses (Fig 4.15) to explain "
        "Fig 4.14's β trend; here the same regimes are produced by the model itself: left, the LQR closed loop's "
        f"damping factors against β (α = 1, η = {ETA:g}, {len(betas)} values 1e-2 … 1e3, θ = 0° adaptive diamond); "
        "right, the tip responses to a unit flapwise impulse for no control and selected β. "
        + (f"The lowest mode reaches ξ1 = 1 (its roots become real) at β ≈ {crit:.3g} on this grid; " if crit else "")
        + "time to fall below 5 % of the peak: " + "; ".join(f"{lab}: {ts:.3g} s" for lab, ts in info)
        + ". Thesis trend \"damping time is longest undamped, shortest near critical damping, and grows again when "
        "overdamped\", and \"critical at β ≈ 10\": reproduced (the shortest time is at the ≈ critical β, and β = 100 "
        "takes longer). Overdamped, the slower real root moves toward zero as β grows: the longer decay."
    )
    return fig, cap


__all__ = [f"fig_4_{k}" for k in range(3, 16)]
