"""Figures of the control chapter (matplotlib, Agg backend): gain sweeps (Figs 4.6–4.11 kind) and impulse
responses (Figs 4.12–4.15 kind). Pure presentation: every number comes from the caller."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def first_of(mapping):
    return next(iter(mapping.values()))


def _finish(fig, path, title: str = "") -> None:
    """Optional title, tight layout, save at 120 dpi, close."""
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)

def shade_status(ax, x, status) -> None:
    """Shade the x-ranges of a 1-D sweep where the design is unstable (red) or invalid (grey), each band
    reaching half-way to the neighbouring points, labelled once for the legend. ``status``:
    :mod:`jaxbeam.status` codes per point (x monotonic)."""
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


def gain_sweep_figure(sweeps: Mapping[float, object], path, *, title: str = "", n_modes: int = 1):
    """Damped frequencies (rad/s) and damping factors of the first tracked modes against the gain, one
    curve per ply angle; gains where the loop is unstable at some angle are shaded red. ``sweeps`` maps ply
    angle (deg) → :class:`~jaxbeam.control.closed_loop.SweepResult` (all over the same gains)."""
    fig, (ax_w, ax_x) = plt.subplots(1, 2, figsize=(11, 4.2))
    for angle, s in sweeps.items():
        for r in range(min(n_modes, s.eigenvalues.shape[1])):
            ls = "-" if r == 0 else "--"
            lab = f"θ = {angle:g}°" + ("" if n_modes == 1 else f", mode {r + 1}")
            ax_w.plot(s.gains, s.damped_frequencies[:, r], ls, label=lab)
            ax_x.plot(s.gains, s.damping[:, r], ls, label=lab)
    for ax in (ax_w, ax_x):  # gains where any mode grows (e.g. past the divergence K_p), for any angle
        shade_status(ax, first_of(sweeps).gains, np.max([s.status for s in sweeps.values()], axis=0))
    name = {"kp": "proportional gain $K_p$ (–)", "kv": "velocity gain $K_v$ (s)"}
    first = first_of(sweeps)
    for ax in (ax_w, ax_x):
        ax.set_xlabel(name.get(first.gain_name, first.gain_name))
        if first.gain_name == "kv" and np.all(first.gains > 0):
            ax.set_xscale("log")
        ax.grid(True, alpha=0.3)
    ax_w.set_ylabel("damped frequency ω_d (rad/s)")
    ax_x.set_ylabel("damping factor ξ (–)")
    ax_x.legend(fontsize=8)
    _finish(fig, path, title)


def response_figure(t, histories: Mapping[str, tuple[Sequence[float], Sequence[float]]], path, *, title=""):
    """Tip deflection (m) and tip rotation (rad) against time (s) for each control law.
    ``histories`` maps a label → (deflection, rotation)."""
    fig, (ax_d, ax_r) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for lab, (d, r) in histories.items():
        ax_d.plot(t, d, label=lab, lw=1.0)
        ax_r.plot(t, r, label=lab, lw=1.0)
    ax_d.set_ylabel("tip deflection (m)")
    ax_r.set_ylabel("tip rotation (rad)")
    ax_r.set_xlabel("time (s)")
    for ax in (ax_d, ax_r):
        ax.grid(True, alpha=0.3)
    ax_d.legend(fontsize=8)
    _finish(fig, path, title)


__all__ = ["gain_sweep_figure", "response_figure", "shade_status"]
