"""Figures of the control chapter: gain sweeps (Figs 4.6–4.11 kind) and impulse responses (Figs 4.12–4.15
kind). Pure presentation: every number comes from the caller (:func:`modal_truncation` only re-expresses a
computed response).

The figures are built as :class:`matplotlib.figure.Figure` objects, without pyplot, so importing this module
never chooses or switches a backend (a notebook keeps its own); ``Figure.savefig`` needs none. Every function
returns its Figure, saves it when given a ``path`` and draws into the caller's axes when given ``ax`` (one
``Axes``, or a pair for the two-panel figures), so figures can be composed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

#: what a control-law key of :func:`response_figure` means
LAW_LABELS = {
    "none": "open loop (no control)",
    "proportional": "proportional feedback (K_p)",
    "velocity": "velocity feedback (K_v)",
    "lqr": "LQR (optimal state feedback)",
}

#: |ξ| below this is zero to round-off (not marked unstable)
XI_TOL = 1e-9

#: samples per period of the highest frequency kept by :func:`sampling_cutoff`
SAMPLES_PER_PERIOD = 8.0


def first_of(mapping):
    return next(iter(mapping.values()))


def new_axes(ax=None, nrows: int = 1, ncols: int = 1, figsize=(6.4, 4.2), **kw):
    """(Figure, axes): the caller's ``ax`` (one Axes or a sequence of nrows × ncols of them) and its figure,
    or a new pyplot-free :class:`~matplotlib.figure.Figure` with a constrained layout. ``axes`` is one Axes when
    nrows = ncols = 1, else a flat list."""
    n = nrows * ncols
    if ax is not None:
        axes = [ax] if n == 1 and not isinstance(ax, (list, tuple, np.ndarray)) else list(np.ravel(ax))
        if len(axes) != n:
            raise ValueError(f"ax: this figure needs {n} axes, got {len(axes)}")
        return axes[0].figure, (axes[0] if n == 1 else axes)
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, (axes[0, 0] if n == 1 else list(axes.ravel()))


def save(fig, path=None, title: str = "", dpi: int = 120):
    """Optional suptitle; save to ``path`` (when given) at ``dpi``; return the figure."""
    if title:
        fig.suptitle(title)
    if path is not None:
        from jaxbeam.io.atomic import atomic_savefig

        atomic_savefig(fig, path, dpi=dpi)
    return fig


def _finish(fig, path, title: str = ""):  # the old name
    return save(fig, path, title)


def shade_status(ax, x, status) -> None:
    """Shade the x-ranges of a 1-D sweep where the design is unstable (red) or invalid (grey), each band
    reaching half-way to the neighbouring points, labelled once for the legend ("unstable", "invalid").
    ``status``: :mod:`jaxbeam.status` codes per point (x monotonic)."""
    from jaxbeam.status import runs

    x, status = np.asarray(x, float), np.asarray(status, int)
    if x.size < 2:
        return
    mid = 0.5 * (x[1:] + x[:-1])
    lo = np.concatenate([[x[0] - (mid[0] - x[0])], mid])
    hi = np.concatenate([mid, [x[-1] + (x[-1] - mid[-1])]])
    for code, color, label in ((1, "tab:red", "unstable"), (2, "0.55", "invalid")):
        for n, (i, j) in enumerate(runs(status == code)):
            a, b = sorted((lo[i], hi[j]) if x[-1] > x[0] else (hi[i], lo[j]))
            ax.axvspan(a, b, color=color, alpha=0.15, lw=0, label=label if n == 0 else None)


def mark_unstable(ax, x, y, bad, *, label: str | None = "unstable") -> None:
    """Overlay the points ``bad`` (bool) of the curve (x, y) with a wide translucent red band and red
    crosses, labelled once (``label``) — a growing mode stays visible even when other curves are stable."""
    x, y, bad = np.asarray(x, float), np.asarray(y, float), np.asarray(bad, bool)
    if not np.any(bad):
        return
    from jaxbeam.status import runs

    keep = np.zeros_like(bad)  # the band over each run, reaching the neighbouring points
    for i, j in runs(bad):
        keep[max(i - 1, 0) : j + 2] = True
    ax.plot(x, np.where(keep, y, np.nan), color="tab:red", lw=6, alpha=0.3, solid_capstyle="round", zorder=1)
    every = max(1, int(np.count_nonzero(bad)) // 12)  # crosses at most ~12 per curve, the band is continuous
    ax.plot(x[bad], y[bad], "x", color="tab:red", ms=6, mew=1.5, markevery=every, label=label, zorder=3)


def unstable_legend_entry(ax, label: str = "unstable") -> None:
    """A legend entry (no data) matching :func:`mark_unstable`'s band and crosses, appended last."""
    ax.plot([], [], "x-", color="tab:red", lw=6, alpha=0.5, ms=6, mew=1.5, label=label)


def _mode_name(mode_labels, angle, r: int) -> str:
    if isinstance(mode_labels, Mapping):
        mode_labels = mode_labels.get(angle)
    if mode_labels is not None and r < len(mode_labels):
        return f"{mode_labels[r]} (branch {r + 1})"
    return f"branch {r + 1}"


def gain_sweep_figure(sweeps: Mapping[float, object], path=None, *, title: str = "", n_modes: int = 1,
                      mode_labels=None, ax=None):
    """Damped frequencies (rad/s) and damping factors (–) of the first tracked modes against the gain, one
    curve per ply angle. A branch with ξ < 0 is marked unstable there (red band and crosses, legend
    "unstable"), so is, with several ply angles, every branch of an angle whose design is unstable there (a
    growing mode, tracked or not), and gains where every angle is unstable are shaded red (grey: invalid). ``sweeps`` maps ply angle (deg) →
    :class:`~jaxbeam.control.closed_loop.SweepResult` (all over the same gains); ``mode_labels``: a name per
    tracked branch (e.g. :func:`jaxbeam.control.closed_loop.mode_labels` at the first gain: "flapwise",
    "chordwise", "torsional"), or a mapping ply angle → such a list; without it the branches are numbered.
    ``ax``: a pair of Axes (frequency, damping) to draw into. Returns the Figure (saved to ``path`` if given)."""
    fig, (ax_w, ax_x) = new_axes(ax, 1, 2, figsize=(11, 4.4))
    first = first_of(sweeps)
    marked = False
    for angle, s in sweeps.items():
        st = np.asarray(s.status)
        for r in range(min(n_modes, s.eigenvalues.shape[1])):
            ls = "-" if r == 0 else "--"
            named = n_modes > 1 or mode_labels is not None
            lab = f"θ = {angle:g}°" + (f", {_mode_name(mode_labels, angle, r)}" if named else "")
            (line,) = ax_w.plot(s.gains, s.damped_frequencies[:, r], ls, label=lab)
            ax_x.plot(s.gains, s.damping[:, r], ls, label=lab, color=line.get_color())
            # ξ < 0: this branch grows; with several angles also where this angle's design is unstable
            bad = (np.asarray(s.damping[:, r]) < -XI_TOL) | ((st == 1) & (len(sweeps) > 1))
            for a, y in ((ax_w, s.damped_frequencies[:, r]), (ax_x, s.damping[:, r])):
                mark_unstable(a, s.gains, y, bad, label=None)
            marked = marked or bool(np.any(bad))
    if marked:
        unstable_legend_entry(ax_x, "unstable (ξ < 0 or a growing mode)")
    all_status = np.min([np.asarray(s.status) for s in sweeps.values()], axis=0)  # unstable at every angle
    for a in (ax_w, ax_x):
        shade_status(a, first.gains, all_status)
    xi = np.concatenate([np.ravel(s.damping[:, :n_modes]) for s in sweeps.values()])
    xi = xi[np.isfinite(xi)]
    if xi.size and np.max(np.abs(xi)) < 1e-9:  # no damping (e.g. proportional feedback): ξ = 0 to round-off
        ax_x.set_ylim(-0.01, 0.01)
        ax_x.text(0.5, 0.92, f"ξ = 0 to round-off (|ξ| < {max(np.max(np.abs(xi)), 1e-300):.0e})",
                  transform=ax_x.transAxes, ha="center", fontsize=8)
    ax_x.axhline(0.0, color="k", lw=0.8)
    name = {"kp": "proportional gain $K_p$ (–)", "kv": "velocity gain $K_v$ (s)"}
    for a in (ax_w, ax_x):
        a.set_xlabel(name.get(first.gain_name, first.gain_name))
        if first.gain_name == "kv" and np.all(first.gains > 0):
            a.set_xscale("log")
        a.grid(True, alpha=0.3)
    ax_w.set_ylabel("damped frequency ω_d (rad/s)")
    ax_x.set_ylabel("damping factor ξ (–)")
    ax_x.legend(fontsize=8)
    return save(fig, path, title)


def sampling_cutoff(t, samples_per_period: float = SAMPLES_PER_PERIOD) -> float:
    """The highest angular frequency (rad/s) the time samples ``t`` draw without aliasing, with a margin:
    2π / (samples_per_period · Δt) (Nyquist π/Δt at samples_per_period = 2), Δt the largest step."""
    dt = float(np.max(np.diff(np.asarray(t, float)))) if np.size(t) > 1 else np.inf
    return 2.0 * np.pi / (samples_per_period * dt) if dt > 0 else np.inf


def _jit_generalized_eigh():
    """:func:`jaxbeam.linalg.generalized_eigh` compiled once (eagerly it dispatches dozens of small programs)."""
    global _GEIGH
    if _GEIGH is None:
        import jax

        from jaxbeam.linalg import generalized_eigh

        _GEIGH = jax.jit(generalized_eigh)
    return _GEIGH


_GEIGH = None


def modal_truncation(structure, response, cutoff: float, direction: str = "flap"):
    """(tip deflection (T,) m, tip rotation (T,) rad) of an impulse ``response``
    (:func:`jaxbeam.control.response.impulse_response` on ``structure``) carried by the open-loop modes below
    ``cutoff`` (rad/s) only — the closed-loop motion is exact, only the content the time samples cannot draw
    (higher modes, which alias) is left out. Traceable (jax.numpy)."""
    import jax.numpy as jnp

    from jaxbeam.control.response import tip_force_vector

    lam, Phi = _jit_generalized_eigh()(structure.K, structure.M)  # the open-loop modes of the response's state
    Om = jnp.sqrt(lam)
    N = Om.shape[0]
    f = jnp.asarray(tip_force_vector(structure.model, structure.n_terms, direction))
    rot = structure.F[:, 0 if direction == "flap" else 1]
    eta = jnp.where(Om < cutoff, 1.0, 0.0)[None, :] * response.states[:, :N] / Om[None, :]
    return eta @ (Phi.T @ f), eta @ (Phi.T @ rot)


def cutoff_text(t, cutoff: float | None) -> str:
    """What a response plot shows, for its title: the modal cutoff, or the sampling's resolvable band."""
    dt = float(np.max(np.diff(np.asarray(t, float)))) if np.size(t) > 1 else float("nan")
    if cutoff is not None and np.isfinite(cutoff):
        return (f"open-loop modes below {cutoff:.4g} rad/s ({cutoff / (2 * np.pi):.3g} Hz) shown, "
                f"higher ones omitted (Δt = {1e3 * dt:.3g} ms)")
    return f"all modes; Δt = {1e3 * dt:.3g} ms: content above π/Δt = {np.pi / dt:.4g} rad/s aliases"


def response_figure(t, histories: Mapping[str, tuple[Sequence[float], Sequence[float]]], path=None, *, title="",
                    direction: str | None = None, labels: Mapping[str, str] | None = None,
                    cutoff: float | None = None, ax=None):
    """Tip deflection (m) and tip rotation (rad) against time (s) for each control law. ``histories`` maps a
    control law ("none", "velocity", …, or any label) → (deflection, rotation); ``labels``: the legend text per
    key (e.g. {"velocity": "velocity feedback, K_v = 0.1 s"}; default :data:`LAW_LABELS`); ``direction``:
    "flap" or "chord", the excited plane, named on the axes; ``cutoff`` (rad/s): the histories hold only the
    open-loop modes below it (:func:`modal_truncation`), said in the title — without it the title gives the
    band the sampling resolves. ``ax``: a pair of Axes (deflection, rotation). Returns the Figure."""
    fig, (ax_d, ax_r) = new_axes(ax, 2, 1, figsize=(9, 6.2), sharex=True)
    labels = {**LAW_LABELS, **(labels or {})}
    for key, (d, r) in histories.items():
        ax_d.plot(t, d, label=labels.get(key, key), lw=1.0)
        ax_r.plot(t, r, label=labels.get(key, key), lw=1.0)
    plane = {"flap": ("flapwise", "v₀(L)", "θx(L)"), "chord": ("chordwise", "u₀(L)", "θy(L)")}.get(direction)
    if plane:
        ax_d.set_ylabel(f"tip {plane[0]} deflection {plane[1]} (m)")
        ax_r.set_ylabel(f"tip rotation {plane[2]} (rad)")
    else:
        ax_d.set_ylabel("tip deflection (m)")
        ax_r.set_ylabel("tip rotation (rad)")
    ax_r.set_xlabel("time t (s)")
    for a in (ax_d, ax_r):
        a.grid(True, alpha=0.3)
    ax_d.legend(fontsize=8)
    ax_d.set_title(cutoff_text(t, cutoff), fontsize=8)
    return save(fig, path, title)


__all__ = ["gain_sweep_figure", "response_figure", "shade_status", "mark_unstable", "unstable_legend_entry", "modal_truncation",
           "sampling_cutoff", "new_axes", "save", "LAW_LABELS"]
