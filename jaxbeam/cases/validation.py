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
"""

from __future__ import annotations

import csv
from importlib import resources

import jax.numpy as jnp
import numpy as np

from jaxbeam.cases.examples import box_beam_table_3_1
from jaxbeam.dynamics.modes import modes
from jaxbeam.structure.laminate import laminate, laminate_stiffness, rotated_reduced_stiffness
from jaxbeam.structure.materials import orthotropic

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


def all_rows() -> list[dict]:
    """Every comparison the project can check."""
    return clt_rows() + table_3_2_rows() + timoshenko_rows()
