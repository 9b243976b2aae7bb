"""Reproduction of the published numbers the project can check (docs/theory.md §9), as comparison rows.

Each row: ``table``, ``case``, ``quantity``, ``ours``, ``published``, ``column``, ``tolerance`` (relative;
``None`` = reported, not checked), ``error`` (relative) and ``ok``. The published values ship with the
package (``jaxbeam/cases/data/``, copies of the project's ``shared/validation`` files).

* Table 3.2 (box beam, θ = 0, 30, 60, 90°): the four lowest frequencies; checked to 0.1 % with the
  printed SI constants at convergence (n = 12) and to 0.01 % with the imperial source constants at n = 7;
  Librescu & Song's rounded values are reported only.
* Öchsner, Problem 4.2 (classical laminate theory): Q̄, A and D to 1e-6 relative (A16, A26 = 0 absolutely,
  to 1e-6 of A11).
* Tables 4.2–4.7 (piezo-laminated Timoshenko beam), when :mod:`jaxbeam.cli.timoshenko` is available.
* VABS boxes (Popescu & Hodges 2000, [0]6 and [30/0]3 graphite-epoxy, :func:`vabs_rows`): the classical
  compliance (docs/theory.md §10) of the ``"shear-flow"`` section against the inverse of VABS's 6×6 — diagonal
  to 4 %, the extension–twist coupling to 6 % — with the ``"librescu-song"`` section and the NABSA column
  reported only. :func:`vabs_comparison` / :func:`vabs_comparison_markdown` give the same numbers as a table
  (``python -m jaxbeam.cases.validation`` prints it).
* The first-mode damping peak of the diamond wing under velocity feedback (thesis Fig 4.11 and its text on
  Fig 4.13: "maximum damping ratio at around K_v = 0.05", :func:`damping_peak_rows`): the gain at the peak,
  checked to 10 % (the thesis reads it off a plot) for one 1 mm PZT-4 ply per wall serving both channels
  (``channel="both"``), and reported for the default layout of two stacked 0.5 mm layers, whose C11 is half
  as large, so its peak sits at twice the gain (docs/theory.md §5.2).
"""

from __future__ import annotations

import csv
from functools import cache
from importlib import resources

import jax.numpy as jnp
import numpy as np

from jaxbeam.cases.examples import box_beam_table_3_1
from jaxbeam.dynamics.modes import modes
from jaxbeam.structure.laminate import laminate, laminate_stiffness, rotated_reduced_stiffness
from jaxbeam.structure.materials import PSI, orthotropic

TABLE_3_2_SI_TOL = 1e-3
TABLE_3_2_IMPERIAL_TOL = 1e-4
CLT_TOL = 1e-6
N_TERMS_CONVERGED = 12
N_TERMS_THESIS = 7


def read_csv(name: str) -> list[dict[str, str]]:
    """Rows of a packaged validation CSV (comment lines starting with '#' skipped)."""
    text = resources.files("jaxbeam.cases").joinpath("data", name).read_text()
    return list(csv.DictReader(line for line in text.splitlines() if line and not line.startswith("#")))


def _row(table, case, quantity, ours, published, column, tolerance, absolute_scale=None):
    ours, published = float(ours), float(published)
    if absolute_scale is not None:
        error = abs(ours - published) / absolute_scale
    else:
        error = abs(ours / published - 1.0)
    return dict(
        table=table, case=case, quantity=quantity, ours=ours, published=published, column=column,
        tolerance=tolerance, error=error, ok=(tolerance is None or error <= tolerance),
    )


def table_3_2_rows() -> list[dict]:
    rows = []
    for rec in read_csv("box_beam_table_3_2.csv"):
        theta = float(rec["theta_deg"])
        for material, n, tol, label in (
            (None, N_TERMS_CONVERGED, TABLE_3_2_SI_TOL, "SI constants"),
            ("graphite-epoxy-imperial", N_TERMS_THESIS, TABLE_3_2_IMPERIAL_TOL, "imperial constants"),
        ):
            f = np.asarray(modes(box_beam_table_3_1(theta, material), n_terms=n).frequencies[:4])
            case = f"theta={theta:g} deg, {label}, n_terms={n}"
            for k in range(4):
                rows.append(_row("Table 3.2", case, f"omega_{k + 1} (rad/s)", f[k], rec[f"omega_{k + 1}"], "presented", tol))
                if material is None:
                    rows.append(_row("Table 3.2", case, f"omega_{k + 1} (rad/s)", f[k], rec[f"omega_{k + 1}_book"], "Ref. [1] (rounded)", None))
    return rows


def clt_rows() -> list[dict]:
    """Öchsner Problem 4.2: E1 = 129 GPa, E2 = 11 GPa, G12 = 6.6 GPa, ν12 = 0.28; [45/−45/0/90/90/0/−45/45], 1 mm."""
    # Plane-stress Q depends only on the in-plane constants; the out-of-plane ones are any admissible values.
    mat = orthotropic(E1=129e9, E2=11e9, E3=11e9, G12=6.6e9, G13=6.6e9, G23=4e9, nu12=0.28, nu13=0.28, nu23=0.4, rho=1.0)
    lam = laminate([45, -45, 0, 90, 90, 0, -45, 45], 1e-3, mat)
    ls = laminate_stiffness(lam)
    q45, _ = rotated_reduced_stiffness(mat, jnp.deg2rad(45.0))
    q0, _ = rotated_reduced_stiffness(mat, 0.0)
    idx = {"1": 0, "2": 1, "6": 2}
    rows = []
    A11 = float(ls.A[0, 0])
    for rec in read_csv("clt_ochsner_4_2.csv"):
        name, value = rec["quantity"], float(rec["value"])
        if name.startswith("Qbar"):
            ij, ang = name[4:].split("_")
            Q = q45 if ang == "45" else q0
            ours = float(Q[idx[ij[0]], idx[ij[1]]]) / 1e6
        elif name.startswith("Q"):
            ij, _ = name[1:].split("_")
            ours = float(q0[idx[ij[0]], idx[ij[1]]]) / 1e6
        elif name[0] in "AD":
            M, scale = (ls.A, 1e3) if name[0] == "A" else (ls.D, 1e-3)
            ours = float(M[idx[name[1]], idx[name[2]]]) / scale
        else:  # pragma: no cover - data file guard
            raise ValueError(f"unexpected quantity {name!r} in clt_ochsner_4_2.csv")
        absolute = A11 / 1e3 if value == 0.0 else None
        rows.append(_row("Oechsner 4.2", "[45/-45/0/90/90/0/-45/45]", f"{name} ({rec['unit']})", ours, value, "book", CLT_TOL, absolute))
    return rows


def timoshenko_rows() -> list[dict]:
    try:
        from jaxbeam.cli.timoshenko import validation_rows
    except ImportError:
        return []
    out = []
    for r in validation_rows():
        out.append(_row(r["table"], r["case"], "frequency (Hz)", r["ours"], r["published"], r["column"], r["tolerance"]))
    return out


# --- VABS boxes (Popescu & Hodges 2000) ------------------------------------------------------------------

VABS_CSV = "vabs_box_popescu_hodges_2000.csv"
#: relative tolerances of the shear-flow section's classical compliance against VABS: diagonal, couplings
VABS_DIAGONAL_TOL = 0.04
VABS_COUPLING_TOL = 0.06
#: the theory checked against VABS and the one reported beside it (docs/theory.md §10)
VABS_CHECKED_THEORY = "shear-flow"
VABS_REPORTED_THEORY = "librescu-song"
INCH = 0.0254  # m
LBF = 4.4482216152605  # N
#: VABS box geometry (the CSV header): mid-line 0.923 in × 0.507 in, 6 plies of 0.005 in
VABS_BOX = dict(width=0.923 * INCH, depth=0.507 * INCH, ply_thickness=0.005 * INCH)
#: lay-ups as the source lists them (angles from the beam axis, VABS) and in jaxbeam's convention
#: (θ = 90° − α from the contour s toward z, the listed order taken as inner → outer, the same in every wall: CUS)
VABS_LAYUPS = {
    "layup1": ("[0]6", (0, 0, 0, 0, 0, 0)),
    "layup2": ("[30/0]3", (30, 0, 30, 0, 30, 0)),
}
#: the classical compliance entries compared: name → (row, column) in CLASSICAL_ORDER (extension, flap bending,
#: chord bending, twist) and unit
VABS_ENTRIES = {
    "c_NN": ((0, 0), "1/N"),
    "c_flap": ((1, 1), "1/(N m^2)"),
    "c_lag": ((2, 2), "1/(N m^2)"),
    "c_TT": ((3, 3), "1/(N m^2)"),
    "c_NT": ((0, 3), "1/(N m)"),
}
_VABS_COUPLINGS = ("c_NT",)


def vabs_material():
    """AS4/3501-6 of the VABS boxes (the CSV header): E1 = 20.6 Msi, E2 = E3 = 1.42 Msi, G12 = G13 = 0.87 Msi,
    G23 = 4.9 GPa, ν12 = ν13 = 0.30, ν23 = 0.42 (the density does not enter the stiffness)."""
    return orthotropic(E1=20.6e6 * PSI, E2=1.42e6 * PSI, E3=1.42e6 * PSI, G12=0.87e6 * PSI, G13=0.87e6 * PSI,
                       G23=4.9e9, nu12=0.30, nu13=0.30, nu23=0.42, rho=1600.0)


def jaxbeam_angles(vabs_angles_deg) -> tuple[float, ...]:
    """VABS ply angles (from the beam axis) → jaxbeam's (from s toward z): θ = 90° − α (docs/theory.md §1)."""
    return tuple(90.0 - float(a) for a in vabs_angles_deg)


def vabs_stiffness(layup: str, column: str = "vabs") -> np.ndarray:
    """The 6×6 stiffness of ``layup`` (``"layup1"``, ``"layup2"``) from the CSV's ``column`` (``"vabs"`` or
    ``"nabsa"``) in SI, VABS's order (shear x, shear y, axial, M_flap, M_chord, torque).

    The CSV is in lb and in: force–strain entries (indices 1–3) in lb, force–curvature in lb in, moment–curvature
    in lb in², i.e. K_ij × lbf × in^(n_i + n_j) with n = 0 for indices 1–3 and 1 for 4–6.
    """
    K = np.zeros((6, 6))
    found = False
    for rec in read_csv(VABS_CSV):
        if rec["layup"] != layup:
            continue
        found = True
        i, j = int(rec["entry"][1]) - 1, int(rec["entry"][2]) - 1
        K[i, j] = K[j, i] = float(rec[column])
    if not found:
        raise ValueError(f"no lay-up {layup!r} in {VABS_CSV}")
    n = np.array([0, 0, 0, 1, 1, 1])
    return K * LBF * INCH ** (n[:, None] + n[None, :])


def vabs_compliance(layup: str, column: str = "vabs") -> np.ndarray:
    """Classical compliance of the CSV's 6×6: its inverse's block (3, 4, 5, 6) = (axial, M_flap, M_chord, torque),
    i.e. jaxbeam's CLASSICAL_ORDER (extension, flap bending, chord bending, twist); SI."""
    i = [2, 3, 4, 5]
    return np.linalg.inv(vabs_stiffness(layup, column))[np.ix_(i, i)]


@cache
def _section_jit():
    """(section, classical compliance) of a section, jitted: one compilation per theory instead of an eager
    op-by-op evaluation."""
    import jax

    from jaxbeam.structure.section import section_properties
    from jaxbeam.structure.section_matrices import classical_compliance

    def both(points, walls, theory):
        sec = section_properties(points, walls, theory=theory)
        return sec, classical_compliance(sec.a)

    return jax.jit(both, static_argnames="theory")


@cache
def _vabs_box(layup: str, theory: str):
    from jaxbeam.structure.section import box_points, check_section

    _, vabs_angles = VABS_LAYUPS[layup]
    lam = laminate(jaxbeam_angles(vabs_angles), VABS_BOX["ply_thickness"], vabs_material())
    points = box_points(VABS_BOX["width"], VABS_BOX["depth"])
    check_section(points, lam, theory=theory)
    return _section_jit()(points, lam, theory=theory)


def vabs_box_section(layup: str, theory: str):
    """jaxbeam's section (:class:`~jaxbeam.structure.section.SectionProperties`) of a VABS box, CUS."""
    return _vabs_box(layup, theory)[0]


def vabs_box_compliance(layup: str, theory: str) -> np.ndarray:
    """jaxbeam's classical compliance (CLASSICAL_ORDER, SI) of a VABS box under ``theory``."""
    return np.asarray(_vabs_box(layup, theory)[1])


def _vabs_entries(layup: str) -> list[str]:
    """The entries compared for a lay-up: the four diagonal ones, and each coupling VABS has nonzero."""
    Sv = vabs_compliance(layup)
    out = []
    for name, ((i, j), _) in VABS_ENTRIES.items():
        if i == j or abs(Sv[i, j]) > 1e-6 * np.sqrt(Sv[i, i] * Sv[j, j]):
            out.append(name)
    return out


def vabs_comparison() -> list[dict]:
    """Both section theories against VABS (and NABSA) on the boxes' classical compliance.

    One dict per (lay-up, entry): ``layup``, ``layup_vabs`` (the source's notation), ``layup_jaxbeam``,
    ``entry``, ``unit``, ``vabs``, ``nabsa`` (SI), and for each theory its value and its **signed** relative error
    (ours / VABS − 1): ``librescu_song``, ``librescu_song_error``, ``shear_flow``, ``shear_flow_error``,
    ``librescu_song_error_nabsa``, ``shear_flow_error_nabsa``, plus ``tolerance`` (the shear-flow check).

    Couplings are compared with their signs; with θ = 90° − α and the listed plies inner → outer, c_NT of [30/0]3
    comes out with VABS's sign (ours / VABS = +1.049 under shear-flow).
    """
    out = []
    for layup, (label, vabs_angles) in VABS_LAYUPS.items():
        Sv, Sn = vabs_compliance(layup, "vabs"), vabs_compliance(layup, "nabsa")
        ours = {th: vabs_box_compliance(layup, th) for th in (VABS_REPORTED_THEORY, VABS_CHECKED_THEORY)}
        for name in _vabs_entries(layup):
            (i, j), unit = VABS_ENTRIES[name]
            rec = dict(layup=layup, layup_vabs=label, layup_jaxbeam="[" + "/".join(f"{a:g}" for a in
                       jaxbeam_angles(vabs_angles)) + "]", entry=name, unit=unit, vabs=float(Sv[i, j]),
                       nabsa=float(Sn[i, j]),
                       tolerance=VABS_COUPLING_TOL if name in _VABS_COUPLINGS else VABS_DIAGONAL_TOL)
            for th, S in ours.items():
                key = th.replace("-", "_")
                rec[key] = float(S[i, j])
                rec[key + "_error"] = float(S[i, j] / Sv[i, j] - 1.0)
                rec[key + "_error_nabsa"] = float(S[i, j] / Sn[i, j] - 1.0)
            out.append(rec)
    return out


def vabs_comparison_markdown(table: list[dict] | None = None) -> str:
    """:func:`vabs_comparison` as a Markdown table (signed relative errors in %, values SI)."""
    table = vabs_comparison() if table is None else table
    lines = [
        "| lay-up (VABS) | entry | unit | VABS | NABSA | Librescu–Song error | shear-flow error | shear-flow tol. |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in table:
        lines.append(
            f"| {r['layup']} {r['layup_vabs']} | {r['entry']} | {r['unit']} | {r['vabs']:.4e} | {r['nabsa']:.4e} | "
            f"{100 * r['librescu_song_error']:+.2f} % | {100 * r['shear_flow_error']:+.2f} % | "
            f"{100 * r['tolerance']:.0f} % |"
        )
    return "\n".join(lines)


def vabs_rows(table: list[dict] | None = None) -> list[dict]:
    """``jaxbeam validate`` rows of the VABS boxes: shear-flow against VABS checked (4 % diagonal, 6 % couplings);
    Librescu–Song against VABS, and both against NABSA, reported only."""
    table = vabs_comparison() if table is None else table
    rows = []
    for r in table:
        quantity = f"{r['entry']} ({r['unit']})"
        for th in (VABS_CHECKED_THEORY, VABS_REPORTED_THEORY):
            key = th.replace("-", "_")
            case = f"VABS box {r['layup']} {r['layup_vabs']}, {th}"
            tol = r["tolerance"] if th == VABS_CHECKED_THEORY else None
            rows.append(_row("Popescu-Hodges", case, quantity, r[key], r["vabs"], "VABS", tol))
            rows.append(_row("Popescu-Hodges", case, quantity, r[key], r["nabsa"], "NABSA", None))
    return rows


#: thesis text on Figs 4.11 and 4.13: the first-mode damping factor peaks "at around K_v = 0.05" s
THESIS_DAMPING_PEAK_KV = 0.05
DAMPING_PEAK_TOL = 0.10
DAMPING_PEAK_PLY_ANGLE = 0.0
DAMPING_PEAK_N_TERMS = 8


def damping_peak_gain(layout, ply_angle_deg: float = DAMPING_PEAK_PLY_ANGLE, n_terms: int = DAMPING_PEAK_N_TERMS,
                      kv_range=(1e-3, 1.0), n_gains: int = 121) -> tuple[float, float]:
    """(K_v at the peak, s; the peak ξ₁) of the diamond wing's first tracked mode under velocity feedback:
    a tracked log-spaced sweep (:func:`~jaxbeam.control.closed_loop.gain_sweep`), refined by a parabola through
    the three points about the grid maximum in log K_v."""
    from jaxbeam.cases.examples import diamond_wing
    from jaxbeam.control.closed_loop import adaptive_system, gain_sweep

    sys = adaptive_system(diamond_wing(ply_angle_deg=ply_angle_deg), layout, n_terms=n_terms)
    kv = np.logspace(np.log10(kv_range[0]), np.log10(kv_range[1]), n_gains)
    xi = gain_sweep(sys, "kv", kv, n_track=1).damping[:, 0]
    i = int(np.clip(np.nanargmax(xi), 1, n_gains - 2))
    x, y = np.log(kv[i - 1:i + 2]), xi[i - 1:i + 2]
    a, b, c = np.polyfit(x, y, 2)
    x_peak = -b / (2 * a)
    return float(np.exp(x_peak)), float(np.polyval([a, b, c], x_peak))


def damping_peak_rows() -> list[dict]:
    """The thesis's first-mode damping peak gain (:data:`THESIS_DAMPING_PEAK_KV`) against jaxbeam's, diamond wing
    at θ = 0°: one 1 mm PZT-4 ply per wall serving both channels (checked), the default layout (reported)."""
    from jaxbeam.structure.piezo import default_layout, piezo_layer, piezo_layout

    layouts = (
        ("one 1 mm PZT-4 ply per wall, both channels", piezo_layout([piezo_layer("both", 1e-3)]), DAMPING_PEAK_TOL),
        ("default layout, 0.5 mm flap + 0.5 mm chord layers", default_layout("diamond-wing"), None),
    )
    rows = []
    for what, layout, tol in layouts:
        kv, _ = damping_peak_gain(layout)
        rows.append(_row("Fig 4.11/4.13", f"diamond wing θ = {DAMPING_PEAK_PLY_ANGLE:g}°, {what}",
                         "K_v at the first-mode damping peak (s)", kv, THESIS_DAMPING_PEAK_KV, "thesis text", tol))
    return rows


def all_rows() -> list[dict]:
    """Every comparison the project can check."""
    return clt_rows() + table_3_2_rows() + timoshenko_rows() + vabs_rows() + damping_peak_rows()


if __name__ == "__main__":  # pragma: no cover - prints the docs table
    print(vabs_comparison_markdown())
