"""How the thesis's box beam (Table 3.2) moves from the Librescu–Song section to the shear-flow one (docs §10.5).

``python -m jaxbeam.cases.section_theories`` prints the Markdown table of docs/theory.md §10.5: the four lowest
frequencies of the Table 3.1 box ([θ]6 CUS, shearable model, converged n_terms) under both section theories, the
published values, and the shear-flow section's classical compliance and shear stiffnesses relative to
Librescu–Song's, which say where each change comes from.
"""

from __future__ import annotations

import numpy as np

from jaxbeam.cases.examples import box_beam_table_3_1
from jaxbeam.cases.validation import N_TERMS_CONVERGED, read_csv
from jaxbeam.dynamics.modes import modes
from jaxbeam.structure.discretisation import section_stiffness
from jaxbeam.structure.section_matrices import classical_compliance

THEORY_PAIR = ("librescu-song", "shear-flow")


def table_3_2_by_theory(n_terms: int = N_TERMS_CONVERGED, model: str = "shearable") -> list[dict]:
    """One dict per published θ of Table 3.2: ``theta_deg``, ``published`` (4, rad/s), ``librescu-song`` and
    ``shear-flow`` (the 4 lowest ω, rad/s), ``change`` (shear-flow / librescu-song − 1), and the section ratios
    ``compliance_ratio`` (diagonal of the classical compliance, shear-flow / librescu-song, in
    (extension, flap, chord, twist)) and ``shear_ratio`` (a44, a55: shear-flow / librescu-song)."""
    out = []
    for rec in read_csv("box_beam_table_3_2.csv"):
        theta = float(rec["theta_deg"])
        beam = box_beam_table_3_1(theta)
        row = {"theta_deg": theta, "published": [float(rec[f"omega_{k}"]) for k in range(1, 5)]}
        a = {}
        for th in THEORY_PAIR:
            row[th] = np.asarray(modes(beam, n_terms=n_terms, model=model, theory=th).frequencies[:4]).tolist()
            a[th] = np.asarray(section_stiffness(beam.points, beam.walls, theory=th))
        row["change"] = (np.asarray(row["shear-flow"]) / np.asarray(row["librescu-song"]) - 1.0).tolist()
        c = {th: np.diag(np.asarray(classical_compliance(a[th]))) for th in THEORY_PAIR}
        row["compliance_ratio"] = (c["shear-flow"] / c["librescu-song"]).tolist()
        row["shear_ratio"] = [float(a["shear-flow"][i, i] / a["librescu-song"][i, i]) for i in (3, 4)]
        out.append(row)
    return out


def table_3_2_markdown(rows: list[dict] | None = None) -> str:
    """The Markdown table of docs/theory.md §10.5."""
    rows = table_3_2_by_theory() if rows is None else rows
    head = ("| θ | ω (rad/s), published | librescu-song | shear-flow | change | classical compliance ratio "
            "(ext, flap, chord, twist) | shear stiffness ratio (a44, a55) |\n|---|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        f = lambda v: ", ".join(f"{x:.1f}" for x in v)  # noqa: E731
        lines.append(
            f"| {r['theta_deg']:g}° | {f(r['published'])} | {f(r['librescu-song'])} | {f(r['shear-flow'])} | "
            + ", ".join(f"{100 * x:+.1f} %" for x in r["change"]) + " | "
            + ", ".join(f"{x:.3f}" for x in r["compliance_ratio"]) + " | "
            + ", ".join(f"{x:.3f}" for x in r["shear_ratio"]) + " |"
        )
    return "\n".join(lines)


#: VABS 6×6 entries (its order: shear x, shear y, axial, M_flap, M_chord, torque) as jaxbeam Timoshenko indices
#: (TIMOSHENKO_ORDER: extension, shear_x, shear_y, twist, flap, chord) and the sign that maps jaxbeam's to VABS's
#: (chord bending: θy' is minus the right-handed curvature, docs/theory.md §10.3)
_VABS_TIMOSHENKO = {"K11": (1, 1, 1), "K22": (2, 2, 1), "K14": (1, 4, 1), "K25": (2, 5, -1), "K36": (0, 3, 1)}


def vabs_timoshenko_table() -> list[dict]:
    """The transverse-shear entries of VABS's 6×6 (shear stiffnesses and shear–bending, extension–twist couplings)
    against both theories' Timoshenko stiffness: dicts with ``layup``, ``entry``, ``vabs``, ``nabsa`` and each theory's
    value (N, N m; jaxbeam's chord-bending sign flipped to VABS's)."""
    from jaxbeam.cases.validation import VABS_LAYUPS, vabs_box_section, vabs_stiffness
    from jaxbeam.structure.section_matrices import timoshenko_stiffness

    vi = {"K11": (0, 0), "K22": (1, 1), "K14": (0, 3), "K25": (1, 4), "K36": (2, 5)}
    out = []
    for layup in VABS_LAYUPS:
        Kv, Kn = vabs_stiffness(layup), vabs_stiffness(layup, "nabsa")
        ours = {th: np.asarray(timoshenko_stiffness(vabs_box_section(layup, th).a)) for th in THEORY_PAIR}
        for entry, (i, j, sign) in _VABS_TIMOSHENKO.items():
            v = Kv[vi[entry]]
            if v == 0.0:
                continue
            out.append({"layup": layup, "entry": entry, "vabs": float(v), "nabsa": float(Kn[vi[entry]]),
                        **{th: float(sign * ours[th][i, j]) for th in THEORY_PAIR}})
    return out


def vabs_timoshenko_markdown(rows: list[dict] | None = None) -> str:
    """Markdown of :func:`vabs_timoshenko_table` (docs/theory.md §10.2)."""
    rows = vabs_timoshenko_table() if rows is None else rows
    lines = ["| lay-up | entry | VABS | NABSA | librescu-song | shear-flow |", "|---|---|---:|---:|---:|---:|"]
    for r in rows:
        rel = lambda x, ref=r["vabs"]: f"{x:.4g} ({100 * (x / ref - 1):+.1f} %)"  # noqa: E731
        lines.append(f"| {r['layup']} | {r['entry']} | {r['vabs']:.4g} | {rel(r['nabsa'])} | "
                     f"{rel(r['librescu-song'])} | {rel(r['shear-flow'])} |")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(table_3_2_markdown())
    print()
    print(vabs_timoshenko_markdown())
