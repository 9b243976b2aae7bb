"""The control subcommands of the ``jaxbeam`` command line: ``closed-loop``, ``gain-sweep``, ``response``.

No numerics here: every number comes from :mod:`jaxbeam.control.closed_loop`, :mod:`jaxbeam.control.lqr`,
:mod:`jaxbeam.control.response` and :mod:`jaxbeam.control.state_space` (``closed-loop --state-space FILE.npz``).
Every ``--json`` prints one strict JSON object (no NaN: ``null`` with a status field saying why). A design is a
DESIGN.toml (with its ``[piezo]`` and optional ``[control]`` tables, :mod:`jaxbeam.design.control_tables`) or
``--example diamond-wing|box-beam`` with the documented default layout (:data:`jaxbeam.structure.piezo.DEFAULT_LAYOUTS`).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys as _sys
import tempfile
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


def _json_list(a) -> list:
    """A (nested) list of floats for JSON, ``None`` (null) for NaN or inf."""
    a = np.asarray(a, np.float64)
    return [_json_list(v) for v in a] if a.ndim > 1 else [_json_number(v) for v in a]


def _json_pairs(lam) -> list:
    """Complex values as [re, im] pairs for JSON (null for a non-finite part)."""
    return [[_json_number(v.real), _json_number(v.imag)] for v in np.asarray(lam, complex)]


def _finite(obj):
    """``obj`` with every non-finite float (NaN, inf) in its dicts and lists replaced by ``None`` (null)."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def _print_json(out: dict) -> None:
    """Strict JSON on stdout: non-finite numbers as null (next to the status fields that say why), never NaN."""
    print(json.dumps(_finite(out), indent=2, allow_nan=False))


def _check_writable(path: str, option: str) -> None:
    """OSError (one line naming ``option`` and ``path``) unless a file can be created at ``path``: tried by creating
    and removing a temporary file in its folder, before anything is computed."""
    try:
        if os.path.isdir(path):
            raise IsADirectoryError(f"{path!r} is a directory")
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(path)), prefix=".jaxbeam-write-test.")
        os.close(fd)
        os.unlink(tmp)
    except OSError as err:
        reason = err.strerror or str(err)
        raise OSError(f"{option} {path}: cannot write there ({reason})") from err


def _os_error(err: OSError) -> int:
    """Report an OSError as one line on stderr; exit status 2."""
    print(f"jaxbeam: error: {err}", file=_sys.stderr)
    return 2


def _max_real_part_mode(all_eigenvalues, listed, labels, spectrum: str, label_of=None) -> dict | None:
    """Where ``max_real_part`` comes from: the mode of the full spectrum (``all_eigenvalues``, every state of the
    solver) whose eigenvalue has the largest real part, its number in that spectrum's listing order (1-based, the
    order of the listed modes), whether it is among the ``listed`` eigenvalues (and its label). ``None`` when the
    spectrum is not finite (status ``invalid``). The listing order is
    :func:`jaxbeam.control.closed_loop.select_indices`'s, conjugates dropped.
    ``label_of(k)``: the label of mode k (1-based) when not listed."""
    lam = np.asarray(all_eigenvalues, complex)
    if lam.size == 0 or not np.all(np.isfinite(lam)):
        return None
    import jax.numpy as jnp

    from jaxbeam.control.closed_loop import real_mask, select_indices

    is_real = np.asarray(real_mask(jnp.asarray(lam)))
    i_top = int(np.argmax(lam.real))
    top, real = lam[i_top], bool(is_real[i_top])
    top = np.conj(top) if top.imag < 0 and not real else top
    ranked = np.asarray(select_indices(jnp.asarray(lam), lam.size))  # the listing order; conjugates last
    order = lam[ranked][is_real[ranked] | (lam[ranked].imag > 0)]
    k = int(np.argmin(np.abs(order - top)))
    listed = np.asarray(listed, complex)
    hit = np.flatnonzero(np.isclose(listed, top, rtol=1e-12, atol=0.0)) if listed.size else np.array([], int)
    label = labels[int(hit[0])] if hit.size else (label_of(k + 1) if label_of is not None else None)
    return {"mode": k + 1, "of": int(order.size), "spectrum": spectrum, "states": int(lam.size),
            "eigenvalue": _json_pairs([top])[0],
            "oscillatory": not real, "label": label, "listed": bool(hit.size)}


def _gain_text(v, unit: str) -> str:
    """A per-channel gain for a legend: one value when the channels agree."""
    v = np.atleast_1d(np.asarray(v, np.float64))
    return f"{v[0]:g}{unit}" if np.all(v == v[0]) else "[" + ", ".join(f"{x:g}" for x in v) + f"]{unit}"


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
    if args.state_space is not None:  # before anything is read or computed
        try:
            _check_writable(args.state_space, "--state-space")
        except OSError as err:
            return _os_error(err)
    label, beam, layout, st, model = _load(args, args.ply_angle)
    from jaxbeam import status as design_status
    from jaxbeam.control.closed_loop import mode_labels, real_poles_below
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
    label_of = None
    if solver.name == "full":  # the full spectrum is the modal state matrix's: label any of its modes
        def label_of(k):
            return mode_labels(sys, st.gains, k, model=model)[k - 1]
    spectrum = "full" if solver.name == "full" else "reduced"
    out = {
        "design": label,
        "model": model,
        "theory": args.resolved_theory,
        "n_terms": st.n_terms,
        "solver": solver.as_table(),
        "kp": np.asarray(st.gains.kp).tolist(),
        "kv_s": np.asarray(st.gains.kv).tolist(),
        "c11": _json_number(r.c[0]),
        "c22": _json_number(r.c[1]),
        "eigenvalues": _json_pairs(lam[osc]),
        "damping": _json_list(np.asarray(r.damping)[osc]),
        "damped_frequencies_rad_s": _json_list(np.asarray(r.damped_frequencies)[osc]),
        "labels": [lab for lab, o in zip(labels, osc) if o],
        "stable": bool(r.stable),
        "status": design_status.NAMES[int(r.status)],
        "invalid_reason": design_status.reasons(int(r.invalid_reason)),
        "max_real_part": _json_number(r.max_real_part),
        # which mode max_real_part comes from: it ranges over every eigenvalue, listed or not (null when invalid)
        "max_real_part_mode": _max_real_part_mode(r.all_eigenvalues, lam, labels, spectrum, label_of),
        "non_oscillatory_eigenvalues": _json_pairs(lam[~osc & np.isfinite(lam)]),
        # real (overdamped, creeping or divergent) poles below the highest listed oscillatory mode: the mode
        # numbers count oscillatory modes only (docs/theory.md §5.1)
        "real_poles_below_modes_1_per_s": _json_list(real_poles_below(r.all_eigenvalues, lam)),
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
    if args.state_space is not None:
        from jaxbeam.control.state_space import state_space

        ss = state_space(sys, st.gains, weights=st.lqr)  # the full physical plant, whatever the solver
        try:
            ss.save_npz(args.state_space)
        except OSError as err:
            return _os_error(OSError(f"--state-space {args.state_space}: cannot write there "
                                     f"({err.strerror or err})"))
        out["state_space"] = {"file": str(args.state_space), "states": ss.n_states, "inputs": list(ss.input_names),
                              "outputs": list(ss.output_names),
                              "coordinates": "physical Galerkin x = (q, dq/dt); u = actuator voltages (V), "
                                             "y = sensor voltages (V) and their rates (V/s); closed loop A - B K C"}
    if args.json:
        from jaxbeam.provenance import provenance

        out["provenance"] = provenance("jaxbeam closed-loop", model=model, n_terms=st.n_terms, solver=solver.name,
                                       theory=args.resolved_theory)
        _print_json(out)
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
    if out["real_poles_below_modes_1_per_s"]:
        print(f"{len(out['real_poles_below_modes_1_per_s'])} real pole(s) below the listed oscillatory modes (1/s): "
              + ", ".join(f"{v:.6g}" for v in out["real_poles_below_modes_1_per_s"])
              + " - mode numbers count oscillatory modes (docs/theory.md §5.1)")
    where = out["max_real_part_mode"]
    if where is None:
        print("max Re λ = NaN (invalid result)")
    else:
        lab = f", {where['label']}" if where["label"] else ""
        kind = "" if where["oscillatory"] else ", real"
        print(f"max Re λ = {out['max_real_part']:.6g} 1/s from mode {where['mode']} of {where['of']} in the "
              f"{where['spectrum']} spectrum ({where['states']} states{lab}{kind}): "
              + ("listed above" if where["listed"] else f"NOT among the {len(lam)} listed modes"))
    if "state_space" in out:
        s = out["state_space"]
        print(f"wrote the state space ({s['states']} states, {len(s['inputs'])} inputs, {len(s['outputs'])} outputs; "
              f"A, B, C, D, K, K_lqr, Q, R) to {s['file']}")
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
    _require_out(args)
    angles = args.ply_angles if args.ply_angles else [None]
    first = _load(args, angles[0])  # checks the design and reads its file before the model is imported
    from jaxbeam import status as design_status
    from jaxbeam.control.closed_loop import gain_sweep, mode_labels
    from jaxbeam.structure.assembled import assemble_structure

    if args.gain == "kv" and lo > 0:
        values = np.geomspace(lo, hi, args.points)
    else:
        values = np.linspace(lo, hi, args.points)
    sweeps, rows, labels, names = {}, [], {}, {}
    for i, a in enumerate(angles):
        label, beam, layout, st, model = first if i == 0 else _load(args, a)
        sys = assemble_structure(beam, layout, discretisation=_discretisation(args, model, st))
        s = gain_sweep(sys, args.gain, values, base=st.gains, n_track=args.modes)
        sweeps[0.0 if a is None else a] = s
        g0 = st.gains.replace(**{args.gain: np.where(np.asarray(sys.coefficients.present) > 0, values[0], 0.0)})
        names[0.0 if a is None else a] = mode_labels(sys, g0, args.modes, model=model)
        labels[0.0 if a is None else a] = label
        for k, gval in enumerate(s.gains):
            for r in range(s.eigenvalues.shape[1]):
                rows.append([0.0 if a is None else a, gval, r + 1, s.damped_frequencies[k, r], s.damping[k, r],
                             design_status.NAMES[int(s.status[k])]])
    for a, s in sweeps.items():
        ranges = s.unstable_ranges()
        if ranges:
            where = ", ".join(f"{lo:.6g} … {hi:.6g}" if lo != hi else f"{lo:.6g}" for lo, hi in ranges)
            shaded = f" (marked red in {args.out})" if args.out else ""
            design_status.warn(s.status, what=f"gains at θ = {a:g}°" if len(sweeps) > 1 else "gains",
                               detail=f"unstable for {args.gain} in {where}{shaded}")
    if args.out:
        from jaxbeam.plotting import gain_sweep_figure

        gain_sweep_figure(sweeps, args.out, title=f"{label.split(' ')[0]}: {args.gain} sweep", n_modes=args.modes,
                          mode_labels=names)
    if args.csv:
        _write_csv(args.csv, ["ply_angle_deg", args.gain, "mode", "damped_frequency_rad_s", "damping", "status"], rows)
    if args.json:
        out = {
            "design": label if args.ply_angles is None else label.split(" ")[0],
            "model": model,
            "theory": args.resolved_theory,
            "n_terms": st.n_terms,
            "gain": args.gain,
            "gain_unit": "s" if args.gain == "kv" else "dimensionless (V/V)",
            "values": _json_list(values),
            "base_gains": {"kp": np.asarray(st.gains.kp).tolist(), "kv_s": np.asarray(st.gains.kv).tolist()},
            "tracked_modes": args.modes,
            # per ply angle; per gain a status ("ok", "unstable", "invalid"): an invalid gain's numbers are null
            "sweeps": [{
                "ply_angle_deg": None if args.ply_angles is None else float(a),
                "design": labels[a],
                "status": [design_status.NAMES[int(c)] for c in s.status],
                "status_counts": design_status.counts(s.status),
                "max_real_part": _json_list(s.max_real_part),
                "unstable_ranges": [list(r) for r in s.unstable_ranges()],
                "modes": [{"mode": r + 1,
                           "eigenvalues": _json_pairs(s.eigenvalues[:, r]),
                           "damped_frequencies_rad_s": _json_list(s.damped_frequencies[:, r]),
                           "damping": _json_list(s.damping[:, r])} for r in range(s.eigenvalues.shape[1])],
            } for a, s in sweeps.items()],
        }
        return _print_files_json(out, args, "jaxbeam gain-sweep", model, st.n_terms)
    print(_wrote(args))
    return 0


def _require_out(args) -> None:
    """``--out`` is needed unless ``--json`` prints the numbers; ``--out`` and ``--csv`` must be writable (their
    folders are created). Checked before the model is imported: a bad path is one line, exit 2."""
    if not args.out and not args.json:
        raise ValueError("--out FILE.png is required (or --json to print the numbers)")
    for option, path in (("--out", args.out), ("--csv", args.csv)):
        if path:
            try:
                os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
                _check_writable(path, option)
            except OSError as err:
                raise ValueError(str(err) if option in str(err) else f"{option} {path}: {err.strerror or err}") from None


def _print_files_json(out: dict, args, command: str, model: str, n_terms: int) -> int:
    """Print ``out`` with the files written (``figure``, ``csv``) and its provenance as strict JSON; exit status 0."""
    from jaxbeam.provenance import provenance

    out.update(figure=args.out, csv=args.csv,
               provenance=provenance(command, model=model, n_terms=n_terms, theory=args.resolved_theory))
    _print_json(out)
    return 0


def _wrote(args) -> str:
    return "wrote " + " and ".join(f for f in (args.out, args.csv) if f)


def _cmd_response(args) -> int:
    # --t-end > 0 and --points >= 2 are checked before this runs (check_values)
    _require_out(args)
    label, beam, layout, st, model = _load(args, args.ply_angle)
    from jaxbeam.control.closed_loop import gains
    from jaxbeam.control.response import impulse_response
    from jaxbeam.structure.assembled import assemble_structure

    sys = assemble_structure(beam, layout, discretisation=_discretisation(args, model, st))  # once, compiled
    t = np.linspace(0.0, args.t_end, args.points)
    laws = args.law
    hist, cols, responses = {}, {"t_s": t}, {}
    for law in laws:
        g = st.gains
        if law == "proportional" and not np.any(np.asarray(g.kp)):
            raise ValueError("--law proportional needs a non-zero --kp (or kp in [control])")
        if law == "velocity" and not np.any(np.asarray(g.kv)):
            raise ValueError("--law velocity needs a non-zero --kv (or kv in [control])")
        r = impulse_response(sys, t, law=law, g=g if law != "none" else gains(), weights=st.lqr,
                             direction=args.direction)
        responses[law] = r
        hist[law] = (np.asarray(r.tip_deflection), np.asarray(r.tip_rotation))
        cols[f"{law}_deflection_m"] = hist[law][0]
        cols[f"{law}_rotation_rad"] = hist[law][1]
    if args.out:
        from jaxbeam.plotting import modal_truncation, response_figure, sampling_cutoff

        # the plot draws the open-loop modes the samples resolve (kHz modes at 0.2 ms alias into ripple); the CSV
        # and JSON keep every mode's exact samples
        wc = sampling_cutoff(t)
        shown = {law: tuple(np.asarray(v) for v in modal_truncation(sys, responses[law], wc, args.direction))
                 for law in laws}
        g = st.gains
        legend = {"proportional": f"proportional feedback, K_p = {_gain_text(g.kp, '')}",
                  "velocity": f"velocity feedback, K_v = {_gain_text(g.kv, ' s')}",
                  "lqr": f"LQR, alpha = {float(st.lqr.alpha):g}, beta = {float(st.lqr.beta):g}, "
                         f"eta = {float(st.lqr.eta):g}"}
        response_figure(t, shown, args.out, title=f"{label}: unit {args.direction} impulse at the tip",
                        direction=args.direction, labels=legend, cutoff=wc)
    if args.csv:
        _write_csv(args.csv, list(cols), np.stack(list(cols.values()), axis=1).tolist())
    if args.json:

        def one(law):
            d, r = hist[law]
            ok = bool(np.all(np.isfinite(d)) and np.all(np.isfinite(r)))
            # "non-finite": some samples are NaN/inf (null here): the eigensystem of that law failed
            return {"status": "ok" if ok else "non-finite", "tip_deflection_m": _json_list(d),
                    "tip_rotation_rad": _json_list(r)}

        w = st.lqr
        out = {
            "design": label,
            "model": model,
            "theory": args.resolved_theory,
            "n_terms": st.n_terms,
            "direction": args.direction,
            "impulse": f"unit tip impulse (1 N s) along {'y' if args.direction == 'flap' else 'x'}",
            "deflection": "v0(L) (m)" if args.direction == "flap" else "u0(L) (m)",
            "rotation": "theta_x(L) (rad)" if args.direction == "flap" else "theta_y(L) (rad)",
            "kp": np.asarray(st.gains.kp).tolist(),
            "kv_s": np.asarray(st.gains.kv).tolist(),
            "lqr": {"alpha": float(w.alpha), "beta": float(w.beta), "eta": float(w.eta)},
            "laws": list(laws),
            "t_s": _json_list(t),
            "responses": {law: one(law) for law in laws},
        }
        return _print_files_json(out, args, "jaxbeam response", model, st.n_terms)
    print(_wrote(args))
    return 0


def register(subparsers) -> None:
    """Add ``closed-loop``, ``gain-sweep`` and ``response`` to an argparse subparsers object."""
    p = subparsers.add_parser("closed-loop", help="closed-loop eigenvalues, damped frequencies, damping factors")
    _add_design_args(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--convergence", action="store_true", help="also report the change from n_terms to n_terms + 2")
    p.add_argument("--solver", choices=["full", "reduced"], default=None,
                   help="closed-loop solver (default: the design's [analysis] solver, else full, the 2N-state reference)")
    p.add_argument("--state-space", metavar="FILE.npz", default=None,
                   help="also write the open-loop plant (A, B, C, D in physical Galerkin coordinates, inputs the "
                        "actuator voltages, outputs the sensor voltages and rates), the K_p/K_v gain K (closed loop "
                        "A - B K C), the LQR gain K_lqr with its Q, R, and the signal names and units to this file")
    p.set_defaults(func=_cmd_closed_loop)

    p = subparsers.add_parser("gain-sweep", help="tracked frequencies and damping against K_p or K_v (Figs 4.6-4.11)")
    _add_design_args(p, many_angles=True)
    p.add_argument("--gain", choices=["kp", "kv"], required=True)
    p.add_argument("--range", type=KP, nargs=2, metavar=("LO", "HI"), required=True,
                   help="gain range (K_p either sign, e.g. --range -1e6 1e6; K_v >= 0 s)")
    p.add_argument("--points", type=POINTS, default=60, help="number of gains (default 60; K_v log-spaced if LO > 0)")
    p.add_argument("--modes", type=COUNT, default=2, help="tracked modes (default 2)")
    p.add_argument("--out", default=None, help="figure file (PNG; required unless --json)")
    p.add_argument("--csv", help="also write the numbers to this CSV file")
    p.add_argument("--json", action="store_true",
                   help="print the tracked eigenvalues, damped frequencies, damping and status per gain as JSON")
    p.set_defaults(func=_cmd_gain_sweep)

    p = subparsers.add_parser("response", help="tip impulse response under control laws (Figs 4.12-4.15)")
    _add_design_args(p)
    p.add_argument("--law", nargs="+", choices=["none", "proportional", "velocity", "lqr"], default=["none"])
    p.add_argument("--direction", choices=["flap", "chord"], default="flap", help="impulse direction")
    p.add_argument("--t-end", type=T_END, default=0.2, help="end time, s (default 0.2)")
    p.add_argument("--points", type=POINTS, default=1001, help="time samples (default 1001)")
    p.add_argument("--out", default=None, help="figure file (PNG; required unless --json)")
    p.add_argument("--csv", help="also write the histories to this CSV file")
    p.add_argument("--json", action="store_true", help="print the tip histories of every law as JSON")
    p.set_defaults(func=_cmd_response)


__all__ = ["register"]


def _write_csv(path, header, rows) -> None:
    """A header and rows as CSV at ``path``, atomically (:mod:`jaxbeam.io.atomic`)."""
    import io

    from jaxbeam.io.atomic import atomic_write_text

    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(header)
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())
