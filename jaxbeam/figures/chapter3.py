"""Chapter 3 figures: section stiffness quantities and natural frequencies vs ply angle (box beam of Table 3.1,
diamond wing of sec. 3.4). Each ``fig_*`` takes the shared :class:`~jaxbeam.figures.context.Context` and returns
``(Figure, markdown caption)``."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from jaxbeam.cases.examples import BOX, DIAMOND

#: (a_ij index pair, legend text) per panel of the stiffness figures, with the panel's unit
STIFFNESS_PANELS = (
    ("bending and torsion", "N m²", (((2, 2), "a22 chordwise bending"), ((3, 3), "a33 flapwise bending"),
                                     ((7, 7), "a77 torsion"))),
    ("extension and transverse shear", "N", (((1, 1), "a11 extension"), ((4, 4), "a44 chordwise shear"),
                                            ((5, 5), "a55 flapwise shear"))),
    ("couplings", "N m", (((1, 7), "a17 extension–twist"), ((2, 5), "a25 chord bending–flap shear"),
                          ((3, 4), "a34 flap bending–chord shear"))),
    ("restrained warping", "N m⁴", (((6, 6), "a66 warping"),)),
)


def table_3_2_markers(ax, angles, first, second) -> None:
    """The thesis's Table 3.2 columns ``first`` and ``second`` — (values rad/s, colour, column name) — as hollow
    markers over a log frequency axis with :func:`frequency_vs_angle_axes`."""
    for (values, color, name), marker in ((first, "o"), (second, "s")):
        ax.plot(angles, values, marker, mfc="none", color=color, ms=8, label=f"Table 3.2 {name}, thesis")
    ax.set_yscale("log")
    frequency_vs_angle_axes(ax, which="both")


def frequency_vs_angle_axes(ax, which: str = "major") -> None:
    """Axis labels (ply angle θ in deg; natural frequency ω in rad/s), 15° ticks and the grid of a frequency plot."""
    ax.set_xlabel("ply angle θ (deg, from s toward z)")
    ax.set_ylabel("natural frequency ω (rad/s)")
    ax.set_xticks(np.arange(0, 91, 15))
    ax.grid(True, alpha=0.3, which=which)


def _a(sweep, i, j):
    return sweep.a[:, i - 1, j - 1]


def stiffness_figure(sweep, title: str) -> Figure:
    """2×2 panels of a_ij against ply angle (log axes for the positive diagonal terms)."""
    fig = Figure(figsize=(10.0, 7.0), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True).ravel()
    for ax, (name, unit, items) in zip(axes, STIFFNESS_PANELS):
        for (i, j), label in items:
            ax.plot(sweep.angles, _a(sweep, i, j), label=label)
        if i == j:
            ax.set_yscale("log")
        else:
            ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_title(name)
        ax.set_ylabel(f"a_ij ({unit})")
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="best")
    for ax in axes[2:]:
        ax.set_xlabel("ply angle θ (deg, from s toward z)")
        ax.set_xticks(np.arange(0, 91, 15))
    fig.suptitle(title)
    return fig


def _pct(x):
    return f"{100 * x:.2g} %"


def fig_3_3(ctx):
    s = ctx.angle_sweep("box")
    fig = stiffness_figure(s, "Box beam of Table 3.1, [θ]6 CUS: stiffness quantities vs ply angle")
    i45 = int(np.argmin(np.abs(s.angles - 45)))
    a = s.a[i45]
    r = lambda i, j: _a(s, i, j)[-1] / _a(s, i, j)[0]  # noqa: E731
    cap = (
        "Stiffness quantities a_ij (Table A.2) of the Table 3.1 box beam (graphite-epoxy, [θ]6 CUS, mid-line 2b = "
        f"{BOX['width']} m by 2d = {BOX['depth']} m, h = {BOX['thickness']} m) against the ply angle θ = 0-90° "
        "(1° steps), from `section_properties`. Panels by unit: bending and torsion (N m²), extension and transverse "
        "shear (N), the CUS couplings (N m) and restrained warping (N m⁴); the thesis's figure does not say which "
        "a_ij it plots, so every non-zero one is shown. "
        f"Check: at θ = 45° a22 = {a[1, 1]:.6g} N m², a33 = {a[2, 2]:.6g} N m², a44 = {a[3, 3]:.6g} N, "
        f"a25 = {a[1, 4]:.6g} N m = −a34 (docs/theory.md §2 debug values 52.0998, 4.41618, 4.12717e5, 722.145). "
        f"From 0° to 90° the spanwise-fibre bending stiffnesses grow ×{r(2, 2):.3g} (a22) and ×{r(3, 3):.3g} (a33); "
        "the couplings vanish at 0° and 90° and peak in between. The thesis states no trend for this figure."
    )
    return fig, cap


def _published():
    from jaxbeam.cases.validation import read_csv

    rows = read_csv("box_beam_table_3_2.csv")
    th = np.array([float(r["theta_deg"]) for r in rows])
    w = {k: np.array([float(r[f"omega_{k}"]) for r in rows]) for k in (1, 2, 3, 4)}
    return th, w


def _interp(angles, values, at):
    return np.interp(at, angles, values)


def fig_3_4(ctx):
    s = ctx.angle_sweep("box")
    flap = s.first("flapwise", 2)
    th, w = _published()
    fig = Figure(figsize=(8.0, 4.8), layout="constrained")
    ax = fig.add_subplot()
    for k, (col, name) in enumerate(((flap[:, 0], "1st flapwise (jaxbeam)"), (flap[:, 1], "2nd flapwise (jaxbeam)"))):
        ax.plot(s.angles, col, color=f"C{k}", label=name)
    table_3_2_markers(ax, th, (w[1], "C0", "ω_vertical (1st)"), (w[3], "C1", "ω_vertical (2nd)"))
    ax.legend(loc="upper left", fontsize=9)
    ax.set_title("Box beam (Table 3.1): first two flapwise (vertical) bending frequencies")
    err = np.max(np.abs(np.stack([_interp(s.angles, flap[:, 0], th) / w[1], _interp(s.angles, flap[:, 1], th) / w[3]]) - 1))
    cap = (
        "The first two flapwise (vertical, v0/θx) bending frequencies of the Table 3.1 box beam against ply angle "
        f"(0-90°, 1° steps; shearable model, n_terms = {ctx.n_terms}, printed SI constants), modes labelled by the "
        "library's kinetic-energy shares (`modes(...).labels()`). Markers: the thesis's Table 3.2 vertical columns at "
        f"0, 30, 60, 90° (the 60° row's \"Ref.\" 764 is a typo for 2764 and is not used). Largest deviation from the "
        f"printed values: {_pct(err)} (the thesis's \"excellent agreement\" is reproduced). Both frequencies rise "
        f"with θ, ×{flap[-1, 0] / flap[0, 0]:.3g} and ×{flap[-1, 1] / flap[0, 1]:.3g} from 0° to 90°."
    )
    return fig, cap


def fig_3_5(ctx):
    s = ctx.angle_sweep("box")
    chord = s.first("chordwise", 2)
    fourth = s.frequencies[:, 3]
    th, w = _published()
    fig = Figure(figsize=(8.0, 4.8), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(s.angles, chord[:, 0], color="C0", label="1st chordwise (jaxbeam)")
    ax.plot(s.angles, chord[:, 1], color="C1", label="2nd chordwise (jaxbeam)")
    ax.plot(s.angles, fourth, ":", color="C3", lw=2,
            label="4th-lowest frequency (jaxbeam): what Table 3.2 lists as 2nd 'horizontal'")
    table_3_2_markers(ax, th, (w[2], "C0", "ω_horizontal (1st)"), (w[4], "C3", "ω_horizontal (2nd)"))
    ax.legend(loc="lower right", fontsize=8.5)
    ax.set_title("Box beam (Table 3.1): first two chordwise (lateral) bending frequencies")
    lab4 = [s.labels[int(np.argmin(np.abs(s.angles - a)))][3] for a in th]
    gap = chord[:, 1] / fourth - 1
    at = [int(np.argmin(np.abs(s.angles - a))) for a in th]
    err1 = np.max(np.abs(_interp(s.angles, chord[:, 0], th) / w[2] - 1))
    err4 = np.max(np.abs(_interp(s.angles, fourth, th) / w[4] - 1))
    cap = (
        "Chordwise (horizontal, u0/θy) bending frequencies of the Table 3.1 box beam against ply angle (0-90°, 1° "
        f"steps, n_terms = {ctx.n_terms}). **Ambiguity (SPEC §4 erratum):** the thesis's Fig 3.5 plots Table 3.2's "
        "second \"horizontal\" column, which is the 4th-lowest frequency of the coupled system — a flapwise mode "
        "(the 3rd flapwise) for every θ < 90°, and the 2nd chordwise only at 90°. Both are drawn: solid, the true "
        "first two chordwise modes by the library's energy labels; dotted red, the 4th-lowest frequency, the curve "
        "the thesis plots; markers, the printed column. The library labels the 4th-lowest mode "
        + ", ".join(f"{lab} at {a:g}°" for lab, a in zip(lab4, th))
        + "; the true 2nd chordwise mode is "
        + ", ".join(f"{_pct(gap[i])}" for i in at)
        + " above it at 0/30/60/90° (at 90° it is that mode). Between 60° and 90° the modes are strongly coupled and "
        "the label of the higher chordwise branch moves between neighbouring modes where their energy shares cross, "
        "which is what the kinks of the solid orange curve are. "
        f"Against the printed values: 1st chordwise within {_pct(err1)}, the 4th-lowest within {_pct(err4)}."
    )
    return fig, cap


def fig_3_7(ctx):
    s = ctx.angle_sweep("diamond")
    fig = stiffness_figure(s, "Diamond wing (sec. 3.4), [θ]6 CUS: stiffness quantities vs ply angle")
    d22 = np.max(np.abs(_a(s, 2, 2) / _a(s, 3, 3) - 1))
    d44 = np.max(np.abs(_a(s, 4, 4) / _a(s, 5, 5) - 1))
    ratio = np.min(_a(s, 2, 2) / _a(s, 7, 7))
    cap = (
        "Stiffness quantities a_ij of the sec. 3.4 diamond wing (mid-line corners (±0.127, 0), (0, ±0.127) m, "
        f"h = {DIAMOND['thickness']} m, L = {DIAMOND['length']} m, graphite-epoxy [θ]6 CUS) against ply angle "
        "(0-90°, 1° steps), panels by unit as in Fig 3.3. The square diamond's chordwise and flapwise quantities "
        f"coincide: max |a22/a33 − 1| = {d22:.1e}, max |a44/a55 − 1| = {d44:.1e} over all angles (the lines overlap). "
        "Thesis trend \"bending stiffness quantities are dominant\": bending (N m²) and torsion share a unit, and "
        f"a22 ≥ {ratio:.3g} × a77 at every angle; comparing a22 with the shear or extension terms needs a length "
        "scale (their units differ), so the statement holds only in that sense."
    )
    return fig, cap


def freq_vs_angle(ax, s, *, colors=("C0", "C1"), lw=1.8, suffix=""):
    """The first two flapwise (solid) and chordwise (dashed) frequencies of an :class:`AngleSweep`."""
    out = {}
    for label in ("flapwise", "chordwise"):
        f = s.first(label, 2)
        out[label] = f
        for k in range(2):
            style = dict(lw=4.5 * lw / 1.8, alpha=0.45) if label == "flapwise" else dict(ls="--", lw=lw)
            ax.plot(s.angles, f[:, k], color=colors[k], label=f"{'1st' if k == 0 else '2nd'} {label}{suffix}", **style)
    return out


def fig_3_8(ctx):
    s = ctx.angle_sweep("diamond")
    fig = Figure(figsize=(8.0, 4.8), layout="constrained")
    ax = fig.add_subplot()
    f = freq_vs_angle(ax, s)
    frequency_vs_angle_axes(ax)
    ax.legend(loc="upper left", fontsize=9, title="flapwise: wide pale, chordwise: dashed on top (they coincide)", title_fontsize=8)
    ax.set_title("Diamond wing (sec. 3.4): first two bending frequencies")
    d = np.nanmax(np.abs(f["chordwise"] / f["flapwise"] - 1))
    cap = (
        "The first two flapwise (wide pale lines) and chordwise (dashed, drawn on top) bending frequencies of the sec. 3.4 diamond wing "
        f"(no piezo) against ply angle (0-90°, 1° steps, n_terms = {ctx.n_terms}). Thesis trend \"the lateral and "
        "transverse bending frequencies overlap\": reproduced — every frequency is a double eigenvalue, "
        f"max |ω_chord/ω_flap − 1| = {d:.1e}; the library labels each double pair one flapwise, one chordwise. "
        f"ω1 = {f['flapwise'][0, 0]:.4g} rad/s at 0° and {f['flapwise'][-1, 0]:.4g} rad/s at 90°; "
        f"ω2 = {f['flapwise'][0, 1]:.4g} and {f['flapwise'][-1, 1]:.4g} rad/s."
    )
    return fig, cap


__all__ = ["fig_3_3", "fig_3_4", "fig_3_5", "fig_3_7", "fig_3_8", "stiffness_figure", "freq_vs_angle"]
