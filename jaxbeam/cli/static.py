"""``jaxbeam static``: the clamped-free beam's static deflection and twist under a tip load (no numerics here).

.. code-block:: bash

    jaxbeam static --example box-beam --ply-angle 30 --tip-load 0 -100 0 0 0 -5 --json
    jaxbeam static examples/cas_box.toml --tip-load 0 10 0 0 0 0 --theory shear-flow --out static/

The tip load is six numbers, forces F_x F_y F_z in N along x (chord), y (flap), z (span) and moments
M_x M_y M_z in N m **right-handed** about the beam axes; :meth:`jaxbeam.dynamics.static.TipLoad.from_right_handed`
converts them to the loads conjugate to jaxbeam's rotations (M_y enters with its sign flipped, since θy is minus the
right-handed rotation about y). The physics is :func:`jaxbeam.dynamics.static.static_response` and
:func:`~jaxbeam.dynamics.static.static_span`; the default model is :func:`~jaxbeam.dynamics.static.static_model`'s
(the design's ``[analysis]`` model, or ``full`` where the load or the section's couplings need the twist).
Output, in m and rad: the tip displacements and the fields along the span (``null`` in JSON for a field the model
lacks); ``--out DIR`` writes ``static.json`` and a plot ``static.png`` (u0, v0 in mm and φ in deg along z).

Building the parser imports no JAX (``--help`` answers at once); usage errors of this command are one line,
``jaxbeam: error: …``, exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from jaxbeam.cli.main import ANGLE, POINTS, Number, add_theory_arg, load_design_from_args

#: a tip-load component, N or N m, either sign
LOAD = Number(float)
#: ``jaxbeam.structure.galerkin.MODELS`` without importing it
MODELS = ("shearable", "unshearable", "extension-twist", "full")
#: ``jaxbeam.dynamics.static.TIP_COMPONENTS`` and the symbols of the text table
COMPONENTS = ("u0", "v0", "w0", "phi", "theta_x", "theta_y")
LOAD_KEYS = ("fx", "fy", "fz", "mx", "my", "mz")
CONVENTIONS = ("forces fx, fy, fz in N along x (chord), y (flap), z (span); moments mx, my, mz in N m right-handed "
               "about x, y, z; displacements u0, v0, w0 in m along x, y, z; phi in rad right-handed about z; "
               "theta_x in rad right-handed about x; theta_y in rad = minus the right-handed rotation about y "
               "(w = w0 + x theta_y + y theta_x, so u0' = -theta_y and v0' = -theta_x without shear)")


def _one_line_errors(p: argparse.ArgumentParser) -> None:
    """Usage errors of this subcommand as one line ``jaxbeam: error: …`` (exit 2), like its value errors."""

    def error(message):
        p.exit(2, f"jaxbeam: error: {message} (see jaxbeam static --help)\n")

    p.error = error


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``static`` subcommand to an argparse ``subparsers`` object."""
    p = subparsers.add_parser(
        "static",
        help="static deflection and twist under a tip load (tip values and along the span)",
        description="Static response of the clamped-free beam to a tip load: tip displacements and rotations and "
        "their distribution along the span, in m and rad. Forces in N along x (chord), y (flap), z (span); moments "
        "in N m right-handed about x, y, z. Without --model the design's [analysis] model is used, or 'full' when "
        "the load has F_z or M_z or the section couples twist with bending or extension.",
    )
    p.add_argument("design", nargs="?", help="DESIGN.toml (see README)")
    p.add_argument("--example", choices=["diamond-wing", "box-beam"], help="a built-in thesis design instead of a file")
    p.add_argument("--ply-angle", type=ANGLE, default=None, metavar="DEG",
                   help="[theta]6 ply angle for --example (deg, default 0)")
    p.add_argument("--tip-load", type=LOAD, nargs=6, metavar=("FX", "FY", "FZ", "MX", "MY", "MZ"), default=None,
                   help="tip forces (N) along x, y, z and moments (N m) right-handed about x, y, z; any sign, "
                        "e.g. --tip-load 0 -100 0 0 0 -5")
    add_theory_arg(p)
    p.add_argument("--model", choices=MODELS, default=None,
                   help="Galerkin model (default the design's [analysis] model, or full where twist is needed)")
    p.add_argument("--n-terms", type=Number(int), default=None,
                   help="Galerkin terms per field (default the design's [analysis], else 10)")
    p.add_argument("--points", type=POINTS, default=21, help="stations along the span, root to tip (default 21)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", default=None, metavar="DIR", help="write DIR/static.json and the plot DIR/static.png")
    p.set_defaults(func=run)
    _one_line_errors(p)
    return p


def _check_load(values) -> dict[str, float]:
    if values is None:
        raise ValueError("no tip load: give --tip-load FX FY FZ MX MY MZ (N and N m, right-handed moments)")
    load = dict(zip(LOAD_KEYS, (float(v) for v in values)))
    bad = [f"{k}={v!r}" for k, v in load.items() if not math.isfinite(v)]
    if bad:
        raise ValueError(f"--tip-load {', '.join(bad)} must be finite")
    if not any(load.values()):
        raise ValueError("--tip-load is zero: give at least one nonzero force (N) or moment (N m)")
    return load


def compute(design, load: dict[str, float], *, model: str | None = None, n_terms: int | None = None,
            theory: str | None = None, points: int = 21) -> tuple[dict, str | None]:
    """The command's result for a loaded :class:`~jaxbeam.design.file.Design` and a right-handed tip load
    ``{"fx", "fy", "fz", "mx", "my", "mz"}`` (N, N m): ``(result dict in m and rad, note on the model choice or
    None)``. Piezo plies of the design count as structure (no voltage)."""
    from jaxbeam.dynamics.static import UNITS, TipLoad, static_model
    from jaxbeam.structure.assembled import assemble_structure
    from jaxbeam.structure.discretisation import Discretisation, section_stiffness, warn_dropped

    base = design.analysis if design.analysis is not None else Discretisation()
    disc = base.replace(n_terms=n_terms, model=model, theory=theory)
    beam = design.beam
    if design.piezo is not None:
        from jaxbeam.structure.piezo import adaptive_beam

        beam = adaptive_beam(beam, design.piezo)  # the layers' stiffness; static: no feedback
    P = TipLoad.from_right_handed(**load)
    note = None
    if model is None:
        a = section_stiffness(beam.points, beam.walls, theory=disc.theory)
        chosen, note = static_model(disc.model, a, P)
        disc = disc.replace(model=chosen)
    else:
        warn_dropped(beam, disc.model, design.source, theory=disc.theory)
    s = assemble_structure(beam, discretisation=disc)
    r = s.static_response(P)
    span = r.span(n_points=points)
    out = {
        "design": design.source,
        "model": disc.model,
        "theory": disc.theory,
        "n_terms": int(disc.n_terms),
        "load": load,
        "tip": r.tip_dict(absent=None),
        "span": span.as_dict(),
        "units": {**UNITS, "fx": "N", "fy": "N", "fz": "N", "mx": "N m", "my": "N m", "mz": "N m"},
        "conventions": CONVENTIONS,
    }
    return out, note


def figure(result: dict, ax=None):
    """The plot of a :func:`compute` result: u0, v0 (mm) and φ (deg) along z (m); a pyplot-free matplotlib
    ``Figure`` (no backend chosen). ``ax``: a pair of Axes (deflections, twist) to draw into instead."""
    from jaxbeam.plotting import new_axes

    span = result["span"]
    z = np.asarray(span["z"])
    fig, (ax1, ax2) = new_axes(ax, 2, 1, figsize=(7.0, 6.0), sharex=True)
    drawn = False
    for key, label, style in (("u0", "u0 (chordwise, x)", "-"), ("v0", "v0 (flapwise, y)", "--")):
        if span[key] is not None:
            ax1.plot(z, 1e3 * np.asarray(span[key]), style, marker=".", label=label)
            drawn = True
    if not drawn:
        ax1.text(0.5, 0.5, f"the {result['model']} model has no u0, v0", ha="center", va="center",
                 transform=ax1.transAxes)
    else:
        ax1.legend(loc="best")
    ax1.set_ylabel("deflection (mm)")
    ax1.grid(True, alpha=0.3)
    if span["phi"] is not None:
        ax2.plot(z, np.degrees(np.asarray(span["phi"])), "-", color="C2", marker=".", label="φ (twist, about z)")
        ax2.legend(loc="best")
    else:
        ax2.text(0.5, 0.5, f"the {result['model']} model has no twist φ", ha="center", va="center",
                 transform=ax2.transAxes)
    ax2.set_ylabel("twist φ (deg)")
    ax2.secondary_yaxis("right", functions=(np.radians, np.degrees)).set_ylabel("twist φ (rad)")
    ax2.set_xlabel("span z (m)")
    ax2.grid(True, alpha=0.3)
    ld = result["load"]
    fig.suptitle(f"{result['design']}: {result['model']} model, {result['theory']}, n_terms = {result['n_terms']}\n"
                 f"tip load F = ({ld['fx']:g}, {ld['fy']:g}, {ld['fz']:g}) N, "
                 f"M = ({ld['mx']:g}, {ld['my']:g}, {ld['mz']:g}) N m", fontsize=10)
    return fig


def _fmt(v) -> str:
    return f"{'-':>13}" if v is None else f"{v:13.5e}"


def _print_table(out: dict) -> None:
    ld = out["load"]
    print(f"{out['design']}: {out['model']} model, n_terms = {out['n_terms']}, {out['theory']} section")
    print(f"tip load: F = ({ld['fx']:g}, {ld['fy']:g}, {ld['fz']:g}) N, M = ({ld['mx']:g}, {ld['my']:g}, "
          f"{ld['mz']:g}) N m (right-handed about x, y, z)")
    t = out["tip"]
    print("tip: " + ", ".join(f"{k} = -" if t[k] is None else f"{k} = {t[k]:.6g} {out['units'][k]}" for k in COMPONENTS)
          + ("" if t["phi"] is None else f"  (phi = {math.degrees(t['phi']):.6g} deg)"))
    span = out["span"]
    n = len(span["z"])
    rows = sorted(set(np.linspace(0, n - 1, min(n, 11)).round().astype(int).tolist()))
    print(f"{'z (m)':>10} " + " ".join(f"{k + ' (' + out['units'][k] + ')':>13}" for k in COMPONENTS))
    for i in rows:
        print(f"{span['z'][i]:10.5g} " + " ".join(_fmt(None if span[k] is None else span[k][i]) for k in COMPONENTS))
    print("('-': the model lacks the field; theta_y is minus the right-handed rotation about y)")


def run(args) -> int:
    load = _check_load(args.tip_load)
    if args.out is not None and os.path.exists(args.out) and not os.path.isdir(args.out):
        raise ValueError(f"--out {args.out!r} exists and is not a directory")
    design = load_design_from_args(args)  # the file is read and checked before the model is built
    # --model, --n-terms, --theory over the design's [analysis] / [section] theory (compute)
    out, note = compute(design, load, model=args.model, n_terms=args.n_terms, theory=args.theory, points=args.points)
    if note:
        print(f"jaxbeam: note: {note}", file=sys.stderr)
    from jaxbeam.provenance import provenance

    out["provenance"] = provenance("jaxbeam static", model=out["model"], n_terms=out["n_terms"], design=out["design"],
                                   theory=out["theory"])
    if args.out is not None:
        from jaxbeam.io.atomic import atomic_savefig, atomic_write_json

        os.makedirs(args.out, exist_ok=True)
        atomic_write_json(os.path.join(args.out, "static.json"), out)
        atomic_savefig(figure(out), os.path.join(args.out, "static.png"), dpi=120)
    if args.json:
        print(json.dumps(out))
    else:
        _print_table(out)
        if args.out is not None:
            print(f"wrote {os.path.join(args.out, 'static.json')} and {os.path.join(args.out, 'static.png')}")
    return 0


__all__ = ["register", "run", "compute", "figure"]
