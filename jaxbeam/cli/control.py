"""The control subcommands of the ``jaxbeam`` command line: ``closed-loop``, ``gain-sweep``, ``response``.

No numerics here: every number comes from :mod:`jaxbeam.control.closed_loop`, :mod:`jaxbeam.control.lqr` and
:mod:`jaxbeam.control.response`. A design is a DESIGN.toml (with its ``[piezo]`` and optional ``[control]``
tables, :mod:`jaxbeam.design.control_tables`) or ``--example diamond-wing|box-beam`` with the documented default
layout (:data:`jaxbeam.structure.piezo.DEFAULT_LAYOUTS`).
"""

from __future__ import annotations

import argparse
import csv
import json
import warnings

import numpy as np

from jaxbeam.cli.main import ANGLE, COUNT, POINTS, Number, add_theory_arg

#: option types checked before any model is built (jaxbeam.cli.main.check_values); K_p may have either sign
#: (negative softens), K_v < 0 is negative damping
KP = Number(float)
KV = Number(float, 0.0, unit="s", why="a negative velocity gain is negative damping")
T_END = Number(float, 0.0, strict=True, unit="s")


def _json_number(x) -> float | None:
    """A float for JSON, ``None`` (null) for NaN or inf (JSON has no NaN)."""
    v = float(x)
    return v if np.isfinite(v) else None


def _add_design_args(p: argparse.ArgumentParser, *, many_angles: bool = False) -> None:
    p.add_argument("design", nargs="?", help="DESIGN.toml with a [piezo] table")
    p.add_argument("--example", choices=["diamond-wing", "box-beam"], help="a built-in example beam")
    if many_angles:
        p.add_argument("--ply-angles", type=ANGLE, nargs="+", help="ply angles, deg (examples only)")
    else:
        p.add_argument("--ply-angle", type=ANGLE, help="ply angle, deg (examples only; default 0)")
    p.add_argument("--n-terms", type=Number(int), default=None,
                   help="Galerkin terms per field (default the design's [analysis], else [control], else 10)")
    p.add_argument("--model", default=None, choices=["shearable", "unshearable", "extension-twist", "full"],
                   help="Galerkin model (default the design's [analysis] model, else shearable)")
    add_theory_arg(p)
    p.add_argument("--kp", type=KP, default=None, help="proportional gain K_p (dimensionless, either sign)")
    p.add_argument("--kv", type=KV, default=None, help="velocity gain K_v (s, >= 0)")


def _load(args, angle: float | None):
    """(label, beam, layout, settings, model) of the requested design; the discretisation comes from the
    command line, else the design's ``[analysis]``, else ``[control] n_terms``. The choice of design and
    reading its file are checked before the model is imported."""
    if (args.design is None) == (args.example is None):
        raise ValueError("give either a DESIGN.toml file or --example NAME (not both)")
    if args.example is None and angle is not None:
        raise ValueError(f"--ply-angle(s) {angle!r} apply to --example designs; set angles_deg in {args.design}")
    data = None
    if args.example is None:
        from jaxbeam.io.toml import read_toml  # no JAX: an unreadable file or invalid TOML fails at once

        data = read_toml(args.design)
    from jaxbeam.control.closed_loop import gains
    from jaxbeam.control.lqr import lqr_weights
    from jaxbeam.design.control_tables import ControlSettings
    from jaxbeam.design.file import example_design, parse_design
    from jaxbeam.structure.piezo import default_layout

    if args.example is not None:
        d = example_design(args.example, 0.0 if angle is None else angle)
        layout = d.piezo if d.piezo is not None else default_layout(args.example)
        label = f"{args.example} θ={0.0 if angle is None else angle:g}°"
    else:
        d = parse_design(data, source=str(args.design))
        if d.piezo is None:
            raise ValueError(f"{args.design} has no [piezo] table: closed-loop commands need piezo layers")
        layout = d.piezo
        label = str(args.design)
    st = d.control if d.control is not None else ControlSettings(gains=gains(), lqr=lqr_weights())
    kp = st.gains.kp if args.kp is None else args.kp
    kv = st.gains.kv if args.kv is None else args.kv
    an = d.analysis
    n_terms = args.n_terms or (an.n_terms if an is not None else st.n_terms)
    model = args.model or (an.model if an is not None else "shearable")
    from jaxbeam.structure.discretisation import DEFAULT_THEORY, warn_dropped

    args.resolved_theory = args.theory or (an.theory if an is not None else DEFAULT_THEORY)
    warn_dropped(d.beam, model, label, theory=args.resolved_theory)
    st = ControlSettings(gains=gains(kp, kv), lqr=st.lqr, n_terms=n_terms, n_modes=st.n_modes)
    args.design_solver = d.solver  # the design's [analysis] solver (closed-loop honours it)
    return label, d.beam, layout, st, model


def _discretisation(args, model: str, settings):
    """The command's discretisation: ``model``, the settings' n_terms and the resolved section theory."""
    from jaxbeam.structure.discretisation import Discretisation

    return Discretisation(model, settings.n_terms, theory=args.resolved_theory)


def _cmd_closed_loop(args) -> int:
    label, beam, layout, st, model = _load(args, args.ply_angle)
    from jaxbeam import status as design_status
    from jaxbeam.control.closed_loop import mode_labels
    from jaxbeam.control.reduced import DEFAULT_N_STATIC
    from jaxbeam.control.solver import Solver, retained_modes_for
    from jaxbeam.structure.assembled import assemble_structure

    sys = assemble_structure(beam, layout, discretisation=_discretisation(args, model, st))  # once, compiled
    # --solver, else the design's [analysis] solver (an optimum.toml records the optimizer's), else the full reference
    solver = Solver(args.solver) if args.solver is not None else (getattr(args, "design_solver", None) or Solver("full"))
    if solver.name == "reduced":  # retain 4 modes beyond those listed (the rule of optimize.model.WingModel)
        solver = Solver("reduced", retained_modes_for(st.n_modes, solver.retained_modes),
                        solver.static_orders or DEFAULT_N_STATIC)
    r = sys.closed_loop(st.gains, n_modes=st.n_modes, solver=solver.name, retained_modes=solver.retained_modes,
                        static_orders=solver.static_orders)
    labels = mode_labels(sys, st.gains, st.n_modes, model=model)
    osc = np.asarray(r.oscillatory)
    lam = np.asarray(r.eigenvalues)
    out = {
        "design": label,
        "model": model,
        "theory": args.resolved_theory,
        "n_terms": st.n_terms,
        "solver": solver.as_table(),
        "kp": np.asarray(st.gains.kp).tolist(),
        "kv_s": np.asarray(st.gains.kv).tolist(),
        "c11": float(r.c[0]),
        "c22": float(r.c[1]),
        "eigenvalues": [[float(v.real), float(v.imag)] for v in lam[osc]],
        "damping": [float(x) for x in np.asarray(r.damping)[osc]],
        "damped_frequencies_rad_s": [float(x) for x in np.asarray(r.damped_frequencies)[osc]],
        "labels": [lab for lab, o in zip(labels, osc) if o],
        "stable": bool(r.stable),
        "status": design_status.NAMES[int(r.status)],
        "invalid_reason": design_status.reasons(int(r.invalid_reason)),
        "max_real_part": _json_number(r.max_real_part),
        "non_oscillatory_eigenvalues": [[float(v.real), float(v.imag)] for v in lam[~osc]],
    }
    if int(r.status) == design_status.UNSTABLE:
        warnings.warn(f"{label}: the closed loop is UNSTABLE: max Re λ = {float(r.max_real_part):.6g} 1/s > 0"
                      + ("" if solver.name == "full" else " (over the reduced model's states)"),
                      design_status.StatusWarning, stacklevel=1)
    elif int(r.status) == design_status.INVALID:
        warnings.warn(f"{label}: invalid result ({'; '.join(out['invalid_reason'])}): its numbers are NaN",
                      design_status.StatusWarning, stacklevel=1)
    conv = None
    if args.convergence:
        from jaxbeam.dynamics.convergence import convergence

        conv = convergence(beam, layout, discretisation=_discretisation(args, model, st), gains=st.gains,
                           n_modes=st.n_modes)
        out["convergence"] = conv.as_dict()
    if args.json:
        from jaxbeam.provenance import provenance

        out["provenance"] = provenance("jaxbeam closed-loop", model=model, n_terms=st.n_terms, solver=solver.name,
                                       theory=args.resolved_theory)
        print(json.dumps(out, indent=2))
        return 0
    print(f"{label}: C11 = {out['c11']:.6g} N m/rad, C22 = {out['c22']:.6g} N m/rad, "
          f"K_p = {out['kp']}, K_v = {out['kv_s']} s, {out['status'].upper() if out['status'] != 'ok' else 'stable'}"
          + ("" if solver.name == "full" else f" (reduced solver: {r.all_eigenvalues.shape[0]} states, "
             "max Re λ over them only)"))
    print(f"{'mode':>4} {'label':<10} {'Re λ (1/s)':>14} {'ω_d (rad/s)':>14} {'ξ':>10}")
    for i, ((re, im), xi, lab) in enumerate(zip(out["eigenvalues"], out["damping"], out["labels"]), 1):
        print(f"{i:>4} {lab:<10} {re:14.6g} {im:14.6g} {xi:10.5f}")
    for re, _ in out["non_oscillatory_eigenvalues"]:
        print(f"   - real       {re:14.6g} {'':>14} {'':>10}")
    if conv is not None:
        print(f"convergence, n_terms {st.n_terms} -> {st.n_terms + 2}: damping change (absolute) "
              + ", ".join(f"{c:.1e}" for c in conv.damping_change) + "; frequency change (relative) "
              + ", ".join(f"{c:.1e}" for c in conv.damped_frequency_change)
              + ("  (converged to 1e-5)" if conv.converged else "  (NOT converged to 1e-5: raise --n-terms)"))
    return 0


def _cmd_gain_sweep(args) -> int:
    lo, hi = args.range
    if args.gain == "kv" and lo < 0:
        raise ValueError(f"--range {lo!r} {hi!r}: K_v must be >= 0 s")
    if not hi > lo:
        raise ValueError(f"--range {lo!r} {hi!r}: HI must exceed LO")
    angles = args.ply_angles if args.ply_angles else [None]
    first = _load(args, angles[0])  # checks the design and reads its file before the model is imported
    from jaxbeam import status as design_status
    from jaxbeam.control.closed_loop import gain_sweep
    from jaxbeam.plotting import gain_sweep_figure
    from jaxbeam.structure.assembled import assemble_structure

    if args.gain == "kv" and lo > 0:
        values = np.geomspace(lo, hi, args.points)
    else:
        values = np.linspace(lo, hi, args.points)
    sweeps, rows = {}, []
    for i, a in enumerate(angles):
        label, beam, layout, st, model = first if i == 0 else _load(args, a)
        sys = assemble_structure(beam, layout, discretisation=_discretisation(args, model, st))
        s = gain_sweep(sys, args.gain, values, base=st.gains, n_track=args.modes)
        sweeps[0.0 if a is None else a] = s
        for k, gval in enumerate(s.gains):
            for r in range(s.eigenvalues.shape[1]):
                rows.append([0.0 if a is None else a, gval, r + 1, s.damped_frequencies[k, r], s.damping[k, r],
                             design_status.NAMES[int(s.status[k])]])
    for a, s in sweeps.items():
        ranges = s.unstable_ranges()
        if ranges:
            where = ", ".join(f"{lo:.6g} … {hi:.6g}" if lo != hi else f"{lo:.6g}" for lo, hi in ranges)
            design_status.warn(s.status, what=f"gains at θ = {a:g}°" if len(sweeps) > 1 else "gains",
                               detail=f"unstable for {args.gain} in {where} (shaded red in {args.out})")
    gain_sweep_figure(sweeps, args.out, title=f"{label.split(' ')[0]}: {args.gain} sweep", n_modes=args.modes)
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["ply_angle_deg", args.gain, "mode", "damped_frequency_rad_s", "damping", "status"])
            w.writerows(rows)
    print(f"wrote {args.out}" + (f" and {args.csv}" if args.csv else ""))
    return 0


def _cmd_response(args) -> int:
    # --t-end > 0 and --points >= 2 are checked before this runs (check_values)
    label, beam, layout, st, model = _load(args, args.ply_angle)
    from jaxbeam.control.closed_loop import gains
    from jaxbeam.control.response import impulse_response
    from jaxbeam.plotting import response_figure
    from jaxbeam.structure.assembled import assemble_structure

    sys = assemble_structure(beam, layout, discretisation=_discretisation(args, model, st))  # once, compiled
    t = np.linspace(0.0, args.t_end, args.points)
    laws = args.law
    hist, cols = {}, {"t_s": t}
    for law in laws:
        g = st.gains
        if law == "proportional" and not np.any(np.asarray(g.kp)):
            raise ValueError("--law proportional needs a non-zero --kp (or kp in [control])")
        if law == "velocity" and not np.any(np.asarray(g.kv)):
            raise ValueError("--law velocity needs a non-zero --kv (or kv in [control])")
        r = impulse_response(sys, t, law=law, g=g if law != "none" else gains(), weights=st.lqr,
                             direction=args.direction)
        hist[law] = (np.asarray(r.tip_deflection), np.asarray(r.tip_rotation))
        cols[f"{law}_deflection_m"] = hist[law][0]
        cols[f"{law}_rotation_rad"] = hist[law][1]
    response_figure(t, hist, args.out, title=f"{label}: unit {args.direction} impulse at the tip")
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(list(cols))
            w.writerows(np.stack(list(cols.values()), axis=1).tolist())
    print(f"wrote {args.out}" + (f" and {args.csv}" if args.csv else ""))
    return 0


def register(subparsers) -> None:
    """Add ``closed-loop``, ``gain-sweep`` and ``response`` to an argparse subparsers object."""
    p = subparsers.add_parser("closed-loop", help="closed-loop eigenvalues, damped frequencies, damping factors")
    _add_design_args(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--convergence", action="store_true", help="also report the change from n_terms to n_terms + 2")
    p.add_argument("--solver", choices=["full", "reduced"], default=None,
                   help="closed-loop solver (default: the design's [analysis] solver, else full, the 2N-state reference)")
    p.set_defaults(func=_cmd_closed_loop)

    p = subparsers.add_parser("gain-sweep", help="tracked frequencies and damping against K_p or K_v (Figs 4.6-4.11)")
    _add_design_args(p, many_angles=True)
    p.add_argument("--gain", choices=["kp", "kv"], required=True)
    p.add_argument("--range", type=KP, nargs=2, metavar=("LO", "HI"), required=True,
                   help="gain range (K_p either sign, e.g. --range -1e6 1e6; K_v >= 0 s)")
    p.add_argument("--points", type=POINTS, default=60, help="number of gains (default 60; K_v log-spaced if LO > 0)")
    p.add_argument("--modes", type=COUNT, default=2, help="tracked modes (default 2)")
    p.add_argument("--out", required=True, help="figure file (PNG)")
    p.add_argument("--csv", help="also write the numbers to this CSV file")
    p.set_defaults(func=_cmd_gain_sweep)

    p = subparsers.add_parser("response", help="tip impulse response under control laws (Figs 4.12-4.15)")
    _add_design_args(p)
    p.add_argument("--law", nargs="+", choices=["none", "proportional", "velocity", "lqr"], default=["none"])
    p.add_argument("--direction", choices=["flap", "chord"], default="flap", help="impulse direction")
    p.add_argument("--t-end", type=T_END, default=0.2, help="end time, s (default 0.2)")
    p.add_argument("--points", type=POINTS, default=1001, help="time samples (default 1001)")
    p.add_argument("--out", required=True, help="figure file (PNG)")
    p.add_argument("--csv", help="also write the histories to this CSV file")
    p.set_defaults(func=_cmd_response)


__all__ = ["register"]
