"""Figures for optimisation runs and sweeps.

Built as pyplot-free :class:`matplotlib.figure.Figure` objects (:func:`jaxbeam.plotting.new_axes`): importing
or calling these never chooses or switches the matplotlib backend. Every function returns its Figure, saves it
when given a ``path`` (``None``: don't) and draws into the caller's ``ax`` when given one.
"""

from __future__ import annotations

import functools

import numpy as np


def _describe(model, values: dict, names) -> str:
    """``name = value unit`` of the design variables ``names`` (deg, m, s as the names say)."""
    names = [n for n in (names or values) if n in values]
    return ", ".join(f"{n} = {float(values[n]):.4g} {model.link_unit(n)}".rstrip() for n in names)


def _branch_names(n: int, mode_labels=None) -> list[str]:
    """Legend names of ``n`` modes in frequency order: the caller's labels (flapwise, chordwise, …) or
    'mode j' (the j-th lowest)."""
    out = []
    for j in range(n):
        lab = mode_labels[j] if mode_labels is not None and j < len(mode_labels) else None
        out.append(f"mode {j + 1}: {lab}" if lab else f"mode {j + 1}")
    return out


def _plot_columns(ax, x, v, names, rtol: float = 1e-9, **kw):
    """One line per column of ``v`` (n, k); columns equal to round-off share one line and one legend entry
    ('mode 1 = mode 2', e.g. the diamond's flap/chord pair)."""
    v = np.asarray(v, float)
    done = set()
    lines = []
    for j in range(v.shape[1]):
        if j in done:
            continue
        same = [i for i in range(j, v.shape[1]) if i not in done
                and np.allclose(v[:, i], v[:, j], rtol=rtol, atol=0.0, equal_nan=True)]
        done.update(same)
        lines += ax.plot(x, v[:, j], label=" = ".join(names[i] for i in same), **kw)
    return lines


def plot_damping_vs_kv(path, model, values: dict, kvs, xi, names=None, status=None, *, mode_labels=None, ax=None):
    """First damping factors ``xi`` (n, modes) against K_v ``kvs`` (n,) s (both channels) at the design
    ``values`` (computed by :func:`optimize.report.damping_vs_kv`); ``names``: the design variables to state
    in the title (default all of ``values``); ``status`` (n,): K_v ranges where the loop is unstable or
    invalid are shaded (:func:`jaxbeam.plotting.shade_status`); ξ < 0 is marked "unstable" on its curve;
    ``mode_labels``: a name per mode (flapwise, chordwise, …; default 'mode j'). Returns the Figure."""
    from jaxbeam.plotting import XI_TOL, mark_unstable, new_axes, save, shade_status, unstable_legend_entry

    fig, ax = new_axes(ax, figsize=(5.8, 3.9))
    kv_opt = next((float(values[k]) for k in ("kv", "kv_flap", "kv_chord") if k in values), None)
    xi = np.asarray(xi, float)
    k = min(xi.shape[1], 4)
    _plot_columns(ax, kvs, xi[:, :k], _branch_names(k, mode_labels))
    for j in range(k):
        mark_unstable(ax, kvs, xi[:, j], xi[:, j] < -XI_TOL, label=None)
    if np.any(xi[:, :k] < -XI_TOL):
        unstable_legend_entry(ax, "unstable (ξ < 0)")
    if kv_opt is not None:
        ax.axvline(kv_opt, color="k", ls="--", lw=1, label=f"design K_v = {kv_opt:.4g} s")
    if status is not None:
        shade_status(ax, kvs, status)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("velocity gain K_v, both channels [s]")
    ax.set_ylabel("damping factor ξ [–]")
    others = _describe(model, values, [k for k in (names or values) if not k.startswith("kv")])
    ax.set_title("damping vs velocity gain" + (f"\nat {others}" if others else ""), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, path)


@functools.lru_cache(maxsize=8)
def _impulse_function(model, t_end: float, n: int, cutoff: float | None = None):
    """jit(vmap(values → tip flapwise deflection after a unit tip impulse under velocity feedback)): the whole
    path — design, structure, closed-loop eigensystem, response — compiled once for all designs; with a
    ``cutoff`` (rad/s) only the open-loop modes below it (:func:`jaxbeam.plotting.modal_truncation`)."""
    import jax

    from jaxbeam.control.response import impulse_response
    from jaxbeam.structure.assembled import structure_of

    t = np.linspace(0.0, t_end, n)

    def one(values):
        beam, layout, g = model.parts(values)
        s = structure_of(beam, layout, model.discretisation)
        r = impulse_response(s, t, law="velocity", g=g, direction="flap")
        if cutoff is None:
            return r.tip_deflection
        from jaxbeam.plotting import modal_truncation

        return modal_truncation(s, r, cutoff, "flap")[0]

    return t, jax.jit(jax.vmap(one))


def impulse_histories(model, designs: list[dict], t_end: float = 0.3, n: int = 1500, cutoff: float | None = None):
    """(t (n,) s, tip flapwise deflections (len(designs), n) m) after a unit tip impulse (1 N s) under each
    design's velocity feedback (the full closed-loop eigensystem, :mod:`jaxbeam.control.response`).

    The samples are exact at each t; with ``cutoff=None`` they hold every mode, and modes above π/Δt
    (Δt = t_end/(n − 1); kHz modes at the default 0.2 ms) alias into a ripple when drawn as a line. A
    ``cutoff`` (rad/s; e.g. :func:`jaxbeam.plotting.sampling_cutoff` of the times, or ``"auto"`` for it)
    keeps only the open-loop modes below it."""
    import jax.numpy as jnp

    if cutoff == "auto":
        from jaxbeam.plotting import sampling_cutoff

        cutoff = sampling_cutoff(np.linspace(0.0, t_end, n))
    t, f = _impulse_function(model, float(t_end), int(n), None if cutoff is None else float(cutoff))
    keys = sorted(designs[0])
    stacked = {k: jnp.asarray([float(d[k]) for d in designs]) for k in keys}
    return t, np.asarray(f(stacked))


def plot_impulse_before_after(path, model, before: dict, after: dict, t_end: float = 0.3, n: int = 1500,
                              names=None, *, cutoff="auto", ax=None):
    """Tip flapwise deflection after a unit tip impulse (1 N s), initial vs optimised design, under
    their velocity feedback; ``names``: the design variables to state in the legend. ``cutoff`` (rad/s):
    draw only the open-loop modes below it — ``"auto"`` (default): the highest frequency the n samples draw
    without aliasing, 8 samples per period (:func:`jaxbeam.plotting.sampling_cutoff`); ``None``: every mode.
    The title says which. Returns the Figure."""
    from jaxbeam.plotting import cutoff_text, new_axes, sampling_cutoff, save

    t = np.linspace(0.0, t_end, n)
    if cutoff == "auto":
        cutoff = sampling_cutoff(t)
    t, w = impulse_histories(model, [before, after], t_end, n, cutoff=cutoff)
    fig, ax = new_axes(ax, figsize=(6.6, 4.6))
    for label, vals, wk in (("initial", before, w[0]), ("optimised", after, w[1])):
        ax.plot(t, wk, lw=1.2, label=f"{label}: {_describe(model, vals, names)}")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("tip flapwise deflection v₀(L) [m]")
    ax.set_title("tip deflection after a unit flapwise tip impulse (1 N s), velocity feedback\n"
                 + cutoff_text(t, cutoff), fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    return save(fig, path)


#: axis labels of the sweep outputs (SI)
OUTPUT_LABELS = {
    "frequencies": "natural frequency [rad/s]", "damped_frequencies": "damped frequency [rad/s]",
    "damping": "damping factor ξ [–]", "mass": "mass [kg]", "max_real_part": "max Re λ [1/s]",
    "tip_twist": "tip twist φ(L) under the tip load [rad]",
}


def _label_unit(k: str) -> tuple[str, str]:
    """(quantity, unit) of a sweep output (unit '–' where not known: dimensionless)."""
    lab = OUTPUT_LABELS.get(k, f"{k} [–]")
    name, _, unit = lab.rpartition(" [")
    return name, unit.rstrip("]")


def _is_constant(v, rtol: float = 1e-9) -> bool:
    """Every column of ``v`` constant over the sweep to round-off (relative ``rtol``)."""
    v = np.asarray(v, float)
    if not np.all(np.isfinite(v)):
        return False
    scale = max(float(np.abs(v).max()), 1e-300)
    return float(np.ptp(v, axis=0).max()) <= rtol * scale


def plot_sweep_1d(path, variable, x, results: dict, *, mode_labels=None, ax=None):
    """One panel per output against the swept variable; outputs constant over the sweep (to round-off) are
    named in the title ('constant over the sweep: mass = … kg') instead of getting a flat panel. Where the
    sweep's ``status`` says unstable or invalid the range is shaded (red, grey:
    :func:`jaxbeam.plotting.shade_status`) and negative damping is marked "unstable". ``mode_labels``: a name
    per mode column (default 'mode j', the j-th lowest); ``ax``: one Axes per shown panel. Returns the Figure."""
    from jaxbeam.plotting import XI_TOL, mark_unstable, new_axes, save, shade_status, unstable_legend_entry

    keys = [k for k in results if np.asarray(results[k]).ndim in (1, 2)
            and k not in ("tracked_order", "status", "invalid_reason")]
    keys = [k for k in keys if np.any(np.isfinite(np.asarray(results[k], float)))] or keys[:1]
    const = [k for k in keys if _is_constant(results[k])]
    shown = [k for k in keys if k not in const] or keys[:1]
    fig, axes = new_axes(ax, len(shown), 1, figsize=(6.4, 2.6 * len(shown) + 0.5), sharex=True)
    axes = [axes] if len(shown) == 1 else axes
    tracked = "tracked_order" in results
    for a, k in zip(axes, shown):
        v = np.asarray(results[k], float)
        v = v[:, None] if v.ndim == 1 else v
        if v.shape[1] > 1:
            names = _branch_names(v.shape[1], mode_labels)
            if tracked:
                names = [nm.replace("mode", "branch", 1) for nm in names]
            _plot_columns(a, x, v, names)
        else:
            a.plot(x, v[:, 0], label=_label_unit(k)[0])
        name, unit = _label_unit(k)
        a.set_ylabel(f"{name} [{unit}]")
        a.grid(alpha=0.3)
        if "status" in results:
            shade_status(a, x, results["status"])
        if k == "damping" and np.nanmin(v) < -XI_TOL:  # mark ξ < 0 on its curve
            for j in range(v.shape[1]):
                mark_unstable(a, x, v[:, j], v[:, j] < -XI_TOL, label=None)
            unstable_legend_entry(a, "unstable (ξ < 0)")
        if v.shape[1] > 1 or k == "damping" or "status" in results and np.any(np.asarray(results["status"]) != 0):
            a.legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel(f"{variable.name} [{variable.unit or '–'}]")
    if const:
        fixed = ", ".join(f"{_label_unit(k)[0]} = {np.asarray(results[k], float).ravel()[0]:.6g} {_label_unit(k)[1]}"
                          for k in const)
        fig.suptitle(f"constant over the sweep: {fixed}", fontsize=8)
    return save(fig, path)


def objective_quantity(problem):
    """(axis label with unit, value(driver objective, outputs or None) → the physical quantity) of a problem's
    objective, as a user reads it: a maximised damping factor positive, a mass in kg, a tip-twist target as the
    tip twist φ(L) in rad (when the outputs are at hand; else the driver's normalised residual, labelled so)."""
    o = problem.objective
    kind = type(o).__name__
    sign = -1.0 if getattr(o, "maximize", False) else 1.0

    def plain(v, out=None):
        return sign * float(v)

    if kind == "MaximizeMinDamping":
        modes = ", ".join(str(m + 1) for m in o.modes)
        return f"smooth-min damping factor ξ, modes {modes} [–]", plain
    if kind == "MaximizeSeparation":
        return f"ln(ω{o.upper_mode + 1}/ω{o.lower_mode + 1}) [–]", plain
    if kind == "FrequencyPlacement":
        return "placement residual Σ w (ω/ω* − 1)² [–]", plain
    if kind == "MinimizeMass":
        return "mass [kg]", lambda v, out=None: float(out["mass"]) if out and "mass" in out else float(v) * o.scale
    if kind == "TipTwistTarget":
        def twist(v, out=None):
            return float(out["tip_twist"]) if out and "tip_twist" in out else float("nan")
        return "tip twist φ(L) under the tip load [rad]", twist
    return f"objective ({kind}) [–]", plain


def iterate_history(problem, result):
    """(values (n,), feasible (n,) bool or None, outputs-known) of the iterates of ``result`` as the user reads
    them (:func:`objective_quantity`). With the design vector per iterate (``result.history_x``) each iterate is
    re-evaluated (outputs, constraints: feasibility is known); without it only the driver's objective values
    (``result.history``) are, and feasibility is unknown (None)."""
    from .drivers import evaluator

    _, quantity = objective_quantity(problem)
    xs = getattr(result, "history_x", None)
    if xs is not None and len(xs):
        ev = evaluator(problem)
        vals, feas = [], []
        for x in xs:
            e = ev(np.asarray(x, float))
            vals.append(quantity(e.objective, e.outputs))
            ok = e.violation <= problem.constraint_tol and np.isfinite(e.objective)
            st = e.outputs.get("status")
            feas.append(bool(ok and (st is None or int(np.max(st)) != 2)))
        return np.array(vals, float), np.array(feas, bool), True
    h = np.array([quantity(v, None) for v in (result.history or [])], float)
    if h.size and not np.any(np.isfinite(h)):  # e.g. a tip twist without outputs: the driver's residual
        h = np.array([float(v) for v in result.history], float)
        return h, None, False
    return h, None, True
