"""``jaxbeam timoshenko`` and the Tables 4.2–4.7 rows of ``jaxbeam validate`` (no numerics here).

The physics is in :mod:`jaxbeam.cases.timoshenko`; this module only parses arguments, calls it and formats.
It imports the model (and JAX) only inside the functions, so that building the command line's parser stays
fast; the lay-up and method names are repeated here for that reason (tests/test_startup.py checks that they
match the model's).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from importlib import resources

import numpy as np

from jaxbeam.cli.main import COUNT, Number

DATA_FILE = "timoshenko_tables_4_2_to_4_7.csv"
COLUMNS = ("ref21", "analytic", "egm", "dtm")
#: relative tolerance per thesis column. The issue requires the Analytic column (0.2 %); the others are
#: reported only (None): Ref. [21] is ~0.5 % lower, the non-symmetric EGM column is inconsistent with the
#: thesis's own Analytic column (docs/theory.md §6), and DTM repeats the Analytic values.
TOLERANCE = {"analytic": 0.002, "ref21": None, "egm": None, "dtm": None}
_TABLE = {("symmetric", 1): "4.2", ("symmetric", 2): "4.3", ("symmetric", 3): "4.4",
          ("nonsymmetric", 1): "4.5", ("nonsymmetric", 2): "4.6", ("nonsymmetric", 3): "4.7"}
#: ``sorted(jaxbeam.cases.timoshenko.LAYUPS)`` and ``jaxbeam.cases.timoshenko.METHODS``, without importing it
LAYUPS = ("nonsymmetric", "symmetric")
METHODS = ("exact", "galerkin")


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``timoshenko`` subcommand to an argparse ``subparsers`` object."""
    p = subparsers.add_parser(
        "timoshenko",
        help="natural frequencies of the piezo-laminated Timoshenko beam (thesis sec. 4.4.1)",
        description="Clamped-free piezo-laminated Timoshenko beam of thesis sec. 4.4.1 with proportional "
        "feedback F11 = G fbar (phi' + s u0'/h0). Prints frequencies in Hz and rad/s.",
    )
    p.add_argument("--layup", choices=LAYUPS, default="symmetric",
                   help="symmetric [PZT/0/90/90/0/PZT] or nonsymmetric [PZT/0/90/0/90/PZT] (top to bottom)")
    p.add_argument("--gain", type=Number(float), default=0.0,
                   help="proportional feedback gain G (dimensionless, either sign)")
    p.add_argument("--modes", type=COUNT, default=3, help="number of modes (default 3)")
    p.add_argument("--method", choices=METHODS, default="exact",
                   help="exact (transfer-matrix determinant) or galerkin")
    p.add_argument("--sign", type=int, choices=(1, -1, 0), default=1,
                   help="sign s of the u0' term: +1 thesis Analytic/DTM, -1 Ref. [21]")
    p.add_argument("--n-terms", type=Number(int), default=20, help="Galerkin functions per field (default 20)")
    p.add_argument("--shear-rigid", action="store_true", help="shear-rigid limit A55 -> infinity")
    p.add_argument("--json", action="store_true", help="print JSON (frequencies_hz, frequencies_rad_s, fbar, d11)")
    p.set_defaults(func=run)
    return p


def compute(layup: str, gain: float, modes: int = 3, method: str = "exact", sign: int = 1,
            n_terms: int = 20, shear_rigid: bool = False) -> dict:
    """The CLI's result as a dict (SI): frequencies in Hz and rad/s, f̄ (N m²), D11 (N m²)."""
    from jaxbeam.cases import timoshenko as tb

    beam = tb.timoshenko_beam(layup)
    w = np.asarray(tb.timoshenko_frequencies(beam, gain, modes, method, sign=sign, n_terms=n_terms,
                                             shear_deformation=not shear_rigid))
    return {
        "layup": layup,
        "gain": float(gain),
        "method": method,
        "sign": int(sign),
        "shear_deformation": not shear_rigid,
        "frequencies_hz": (w / (2 * math.pi)).tolist(),
        "frequencies_rad_s": w.tolist(),
        "fbar": float(tb.fbar(beam)),
        "d11": float(tb.d11(beam)),
    }


def run(args) -> int:
    res = compute(args.layup, args.gain, args.modes, args.method, args.sign, args.n_terms, args.shear_rigid)
    if args.json:
        from jaxbeam.provenance import provenance

        print(json.dumps({**res, "provenance": provenance("jaxbeam timoshenko", method=args.method)}, indent=2))
        return 0
    print(f"Piezo-laminated Timoshenko beam, {res['layup']} lay-up, G = {res['gain']:g}, "
          f"method = {res['method']}, s = {res['sign']:+d}"
          + ("" if res["shear_deformation"] else ", shear-rigid"))
    print(f"fbar = {res['fbar']:.6g} N m^2, D11 = {res['d11']:.6g} N m^2, D11/fbar = {res['d11'] / res['fbar']:.4f}")
    print(f"{'mode':>4}  {'f (Hz)':>14}  {'omega (rad/s)':>14}")
    for k, (fh, fr) in enumerate(zip(res["frequencies_hz"], res["frequencies_rad_s"]), 1):
        print(f"{k:>4}  {fh:14.6f}  {fr:14.6f}")
    return 0


def published_rows() -> list[dict]:
    """The thesis rows given to the project (Hz), as dicts with layup, G, mode and the four columns."""
    text = resources.files("jaxbeam.cases").joinpath("data", DATA_FILE).read_text()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    out = []
    for r in csv.DictReader(lines):
        out.append({"layup": r["layup"], "G": float(r["G"]), "mode": int(r["mode"]),
                    **{c: float(r[c]) for c in COLUMNS}})
    return out


def validation_rows() -> list[dict]:
    """One dict per (lay-up, G, mode, thesis column) for ``jaxbeam validate``.

    Keys: ``table``, ``case``, ``ours`` (Hz), ``published`` (Hz), ``column``, ``tolerance`` (relative, or
    None for columns reported only). Ours is the exact solution (s = +1, Timoshenko), compared with the
    EGM column through our Galerkin solution (n = 20) and with the other columns through the exact one.
    """
    from jaxbeam.cases import timoshenko as tb

    rows = published_rows()
    n_modes = max(r["mode"] for r in rows)
    cache: dict[tuple[str, float, str], np.ndarray] = {}
    beams = {}
    for r in rows:
        for method in ("exact", "galerkin"):
            key = (r["layup"], r["G"], method)
            if key not in cache:
                beam = beams.setdefault(r["layup"], tb.timoshenko_beam(r["layup"]))
                cache[key] = np.asarray(tb.timoshenko_frequencies_hz(beam, r["G"], n_modes, method))
    out = []
    for r in rows:
        for col in COLUMNS:
            method = "galerkin" if col == "egm" else "exact"
            out.append({
                "table": f"Table {_TABLE[(r['layup'], r['mode'])]}",
                "case": f"Timoshenko {r['layup']} G={r['G']:g} mode {r['mode']} ({method})",
                "ours": float(cache[(r["layup"], r["G"], method)][r["mode"] - 1]),
                "published": r[col],
                "column": col,
                "tolerance": TOLERANCE[col],
            })
    return out
