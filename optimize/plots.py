"""Figures for optimisation runs and sweeps (matplotlib, Agg backend)."""

from __future__ import annotations

import functools

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _describe(model, values: dict, names) -> str:
    """``name = value unit`` of the design variables ``names`` (deg, m, s as the names say)."""
    names = [n for n in (names or values) if n in values]
    return ", ".join(f"{n} = {float(values[n]):.4g} {model.link_unit(n)}".rstrip() for n in names)


def plot_damping_vs_kv(path, model, values: dict, kvs, xi, names=None, status=None):
    """First damping factors ``xi`` (n, modes) against K_v ``kvs`` (n,) s (both channels) at the design
    ``values`` (computed by :func:`optimize.report.damping_vs_kv`); ``names``: the design variables to state
    in the title (default all of ``values``); ``status`` (n,): K_v ranges where the loop is unstable or
    invalid are shaded (:func:`jaxbeam.plotting.shade_status`)."""
    from jaxbeam.plotting import shade_status

    plt = _plt()
    kv_opt = next((float(values[k]) for k in ("kv", "kv_flap", "kv_chord") if k in values), None)
    xi = np.asarray(xi)
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for j in range(min(xi.shape[1], 4)):
        ax.plot(kvs, xi[:, j], label=f"mode {j + 1}")
    if kv_opt is not None:
        ax.axvline(kv_opt, color="k", ls="--", lw=1, label="design K_v")
    if status is not None:
        shade_status(ax, kvs, status)
    ax.set_xlabel("K_v, both channels [s]")
    ax.set_ylabel("damping factor ξ [–]")
    others = _describe(model, values, [k for k in (names or values) if not k.startswith("kv")])
    ax.set_title("damping vs velocity gain" + (f"\nat {others}" if others else ""), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


@functools.lru_cache(maxsize=8)
def _impulse_function(model, t_end: float, n: int):
    """jit(vmap(values → tip flapwise deflection after a unit tip impulse under velocity feedback)): the whole
    path — design, structure, closed-loop eigensystem, response — compiled once for all designs."""
    import jax

    from jaxbeam.control.response import impulse_response
    from jaxbeam.structure.assembled import structure_of

    t = np.linspace(0.0, t_end, n)

    def one(values):
        beam, layout, g = model.parts(values)
        s = structure_of(beam, layout, model.discretisation)
        return impulse_response(s, t, law="velocity", g=g, direction="flap").tip_deflection

    return t, jax.jit(jax.vmap(one))


def impulse_histories(model, designs: list[dict], t_end: float = 0.3, n: int = 1500):
    """(t (n,) s, tip flapwise deflections (len(designs), n) m) after a unit tip impulse (1 N s) under each
    design's velocity feedback (the full closed-loop eigensystem, :mod:`jaxbeam.control.response`)."""
    import jax.numpy as jnp

    t, f = _impulse_function(model, float(t_end), int(n))
    keys = sorted(designs[0])
    stacked = {k: jnp.asarray([float(d[k]) for d in designs]) for k in keys}
    return t, np.asarray(f(stacked))


def plot_impulse_before_after(path, model, before: dict, after: dict, t_end: float = 0.3, n: int = 1500,
                              names=None):
    """Tip flapwise deflection after a unit tip impulse (1 N s), initial vs optimised design, under
    their velocity feedback; ``names``: the design variables to state in the legend."""
    plt = _plt()
    t, w = impulse_histories(model, [before, after], t_end, n)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, vals, wk in (("initial", before, w[0]), ("optimised", after, w[1])):
        ax.plot(t, wk, label=f"{label}: {_describe(model, vals, names)}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tip flapwise deflection [m]")
    ax.set_title("unit tip impulse response")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=1, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


#: axis labels of the sweep outputs (SI)
OUTPUT_LABELS = {
    "frequencies": "natural frequency [rad/s]", "damped_frequencies": "damped frequency [rad/s]",
    "damping": "damping factor ξ [–]", "mass": "mass [kg]", "max_real_part": "max Re λ [1/s]",
    "tip_twist": "tip twist φ(L) under the tip load [rad]",
}


def plot_sweep_1d(path, variable, x, results: dict):
    """One panel per output against the swept variable; outputs constant over the sweep are named in the
    title instead of getting a flat panel. Where the sweep's ``status`` says unstable or invalid the range
    is shaded (red, grey: :func:`jaxbeam.plotting.shade_status`) and negative damping is marked."""
    from jaxbeam.plotting import shade_status

    plt = _plt()
    keys = [k for k in results if np.asarray(results[k]).ndim in (1, 2)
            and k not in ("tracked_order", "status", "invalid_reason")]
    keys = [k for k in keys if np.any(np.isfinite(np.asarray(results[k], float)))] or keys[:1]
    const = [k for k in keys if np.all(np.isfinite(results[k]))
             and np.ptp(np.asarray(results[k]), axis=0).max() <= 1e-12 * max(np.abs(results[k]).max(), 1e-300)]
    shown = [k for k in keys if k not in const] or keys[:1]
    fig, axes = plt.subplots(len(shown), 1, figsize=(6.4, 2.6 * len(shown) + 0.4), sharex=True, squeeze=False)
    for ax, k in zip(axes[:, 0], shown):
        v = np.asarray(results[k])
        v = v[:, None] if v.ndim == 1 else v
        for j in range(v.shape[1]):
            ax.plot(x, v[:, j], label=f"mode {j + 1}" if v.shape[1] > 1 else k)
        ax.set_ylabel(OUTPUT_LABELS.get(k, k))
        ax.grid(alpha=0.3)
        if "status" in results:
            shade_status(ax, x, results["status"])
        if k == "damping" and "status" not in results and np.nanmin(v) < -1e-9:  # no status: mark ξ < 0
            bad = v < -1e-9
            xs = np.broadcast_to(np.asarray(x)[:, None], v.shape)
            ax.plot(xs[bad], v[bad], "x", color="tab:red", ms=7, mew=2, label="ξ < 0: unstable")
        if v.shape[1] > 1 or k == "damping" or "status" in results and np.any(np.asarray(results["status"]) != 0):
            ax.legend(fontsize=7, ncol=2)
    axes[-1, 0].set_xlabel(f"{variable.name} [{variable.unit}]")
    if const:
        fixed = ", ".join(f"{OUTPUT_LABELS.get(k, k).split(' [')[0]} = {np.asarray(results[k]).ravel()[0]:.6g}"
                          + (f" {OUTPUT_LABELS[k].split('[')[1].rstrip(']')}" if k in OUTPUT_LABELS else "") for k in const)
        fig.suptitle(f"constant over the sweep: {fixed}", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
