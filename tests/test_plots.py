"""Report-grade plots (issue 15): no backend is chosen, every plotting function draws into a caller's axes,
every axis has a unit, the convergence plot shows the physical objective and marks infeasible iterates, the
objective map's markers are visible, unstable branches are marked. Unmarked tests use synthetic data (no JAX
compilation)."""

import importlib
import re
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest
from matplotlib.figure import Figure

import jaxbeam  # noqa: F401

UNIT = re.compile(r"[\(\[][^\(\)\[\]]+[\)\]]\s*$")


def _axis_labels(fig):
    out = []
    for a in fig.axes:
        out += [lab for lab in (a.get_xlabel(), a.get_ylabel()) if lab]
    return out


def _assert_units(fig):
    labels = _axis_labels(fig)
    assert labels
    for lab in labels:
        assert lab == "iteration" or UNIT.search(lab), f"axis label without a unit: {lab!r}"


def _legend_texts(ax):
    leg = ax.get_legend()
    return [t.get_text() for t in leg.get_texts()] if leg is not None else []


@pytest.fixture
def no_backend_switch(monkeypatch):
    """A non-Agg backend set through rcParams; matplotlib.use refused (any call would be a backend switch)."""
    old = matplotlib.rcParams["backend"]
    matplotlib.rcParams["backend"] = "svg"

    def refuse(*a, **k):
        raise AssertionError(f"library code called matplotlib.use{a}")

    monkeypatch.setattr(matplotlib, "use", refuse)
    yield
    matplotlib.rcParams["backend"] = old


def test_import_and_plot_keep_the_backend(no_backend_switch, tmp_path):
    import jaxbeam.plotting
    import optimize.plots
    import optimize.report

    for mod in (jaxbeam.plotting, optimize.plots):
        importlib.reload(mod)  # module-level code runs again under the refusing matplotlib.use
    assert matplotlib.get_backend() == "svg"
    fig = jaxbeam.plotting.response_figure(np.linspace(0, 1, 5), {"none": (np.zeros(5), np.zeros(5))},
                                           tmp_path / "r.png")
    assert isinstance(fig, Figure) and (tmp_path / "r.png").read_bytes()[:4] == b"\x89PNG"
    assert matplotlib.get_backend() == "svg"


def _sweep(gains, xi, status):
    xi = np.asarray(xi, float)
    return SimpleNamespace(gain_name="kv", gains=np.asarray(gains, float), eigenvalues=np.zeros(xi.shape, complex),
                           damping=xi, damped_frequencies=100.0 + xi, status=np.asarray(status))


def test_gain_sweep_figure_marks_unstable_branches_and_names_modes():
    from jaxbeam.plotting import gain_sweep_figure

    g = np.linspace(0.0, 0.5, 11)
    stable = _sweep(g, np.stack([g, 0.5 * g], axis=1), np.zeros(11, int))
    bad = _sweep(g, np.stack([-g, -0.5 * g], axis=1), np.r_[0, np.ones(10, int)])
    fig = Figure()
    axes = fig.subplots(1, 2)
    out = gain_sweep_figure({0.0: stable, 60.0: bad}, None, n_modes=2, ax=axes,
                            mode_labels={0.0: ["flapwise", "chordwise"], 60.0: ["chordwise", "flapwise"]})
    assert out is fig
    texts = _legend_texts(axes[1])
    assert any("unstable" in t for t in texts)
    assert any("flapwise" in t for t in texts) and not any(re.search(r"\bmode \d", t) for t in texts)
    # the unstable (ξ < 0) points of the θ = 60° branches are overdrawn in red; the stable ones are not
    red = [ln for ln in axes[1].lines if ln.get_color() == "tab:red" and ln.get_marker() == "x"]
    ys = np.concatenate([np.asarray(ln.get_ydata(), float) for ln in red if len(ln.get_ydata())])
    assert ys.size and np.all(ys < 0)
    _assert_units(fig)


def test_response_figure_axes_labels_and_cutoff():
    from jaxbeam.plotting import response_figure, sampling_cutoff

    t = np.linspace(0.0, 0.2, 1001)
    wc = sampling_cutoff(t)
    assert wc == pytest.approx(2 * np.pi / (8 * 2e-4))
    fig = Figure()
    a = fig.subplots(2, 1)
    response_figure(t, {"none": (t, t), "velocity": (t, t)}, None, ax=a, direction="flap", cutoff=wc,
                    labels={"velocity": "velocity feedback, K_v = 0.1 s"})
    texts = _legend_texts(a[0])
    assert "velocity feedback, K_v = 0.1 s" in texts and "open loop (no control)" in texts
    assert "below" in a[0].get_title() and "rad/s" in a[0].get_title()
    assert "flapwise" in a[0].get_ylabel()
    _assert_units(fig)


def test_damping_vs_kv_and_sweep_1d():
    from optimize.plots import plot_damping_vs_kv, plot_sweep_1d

    model = SimpleNamespace(link_unit=lambda n: {"ply_angle": "deg", "kv": "s"}[n])
    kvs = np.linspace(0.0, 0.6, 13)
    xi = np.stack([np.sin(8 * kvs), np.sin(8 * kvs) * 0.9], axis=1)  # ξ < 0 past K_v = π/8
    fig = Figure()
    ax = fig.subplots()
    plot_damping_vs_kv(None, model, {"ply_angle": 30.0, "kv": 0.2}, kvs, xi, ax=ax,
                       mode_labels=["flapwise", "chordwise"])
    texts = _legend_texts(ax)
    assert any("unstable" in t for t in texts) and any("flapwise" in t for t in texts)
    _assert_units(fig)

    x = np.linspace(0.0, 90.0, 7)
    res = {"frequencies": np.stack([x + 1, x + 1, 3 * x + 2], axis=1), "mass": np.full(7, 22.3) * (1 + 1e-15 * x),
           "status": np.zeros(7, int)}
    fig = plot_sweep_1d(None, SimpleNamespace(name="ply_angle", unit="deg"), x, res)
    assert len(fig.axes) == 1  # the constant mass gets no panel …
    assert "mass = 22.3 kg" in fig._suptitle.get_text()  # … but its value and unit in the title
    assert "mode 1 = mode 2" in _legend_texts(fig.axes[0])  # equal branches share a line
    _assert_units(fig)
    fig2 = Figure()
    ax2 = fig2.subplots()
    assert plot_sweep_1d(None, SimpleNamespace(name="ply_angle", unit="deg"), x, res, ax=ax2) is fig2


def _fake_problem(maximize=True):
    from optimize.objectives import MaximizeMinDamping

    con = SimpleNamespace(describe=lambda: "omega_1 >= 175 rad/s")
    var = [SimpleNamespace(name="ply_angle", unit="deg"), SimpleNamespace(name="kv", unit="s")]
    space = SimpleNamespace(size=2, names=["ply_angle", "kv"], variables=var)
    return SimpleNamespace(objective=MaximizeMinDamping(modes=(0, 1), tau=1e-4), constraints=[con],
                           constraint_tol=1e-6, space=space)


def _result(history, x=(40.0, 0.2), objective=-0.23):
    from optimize.drivers import OptimizeResult

    return OptimizeResult(design={"ply_angle": x[0], "kv": x[1]}, x=np.array(x), objective=objective,
                          initial_objective=-0.18, success=True, message="ok", iterations=len(history),
                          evaluations=len(history), history=list(history), driver="scipy.trust-constr",
                          maximize=True, outputs={})


def test_convergence_plots_the_physical_objective_and_marks_infeasible(monkeypatch):
    import optimize.drivers
    from optimize.report import plot_convergence

    prob = _fake_problem()
    # iterates 1-3 violate the constraint and look better (0.29) than the optimum (0.23)
    driver = [-0.19, -0.29, -0.29, -0.22, -0.23]
    viol = [1.0, 2.0, 0.5, 0.0, 0.0]
    xs = [np.array([k, 0.1]) for k in range(5)]
    table = {x.tobytes(): SimpleNamespace(objective=f, violation=v, outputs={}) for x, f, v in zip(xs, driver, viol)}
    monkeypatch.setattr(optimize.drivers, "evaluator", lambda p: lambda x: table[np.asarray(x, float).tobytes()])
    res = _result(driver)
    res.history_x = xs
    fig = Figure()
    ax = fig.subplots()
    assert plot_convergence(None, res, prob, ax=ax) is fig
    lines = {ln.get_label(): ln for ln in ax.lines}
    hollow = lines["infeasible iterate"]
    assert hollow.get_markerfacecolor() == "none"
    np.testing.assert_allclose(hollow.get_ydata(), [0.19, 0.29, 0.29])  # physical: the maximised ξ, positive
    np.testing.assert_allclose(lines["feasible iterate"].get_ydata(), [0.22, 0.23])
    assert any(k.startswith("reported optimum: 0.23") for k in lines)
    assert "ξ" in ax.get_ylabel() and ax.get_ylabel().endswith("[–]") and len(ax.get_ylabel()) < 50
    _assert_units(fig)
    # without the iterates' designs: the driver's values, sign as the report prints them, feasibility unknown
    fig2 = plot_convergence(None, _result(driver), prob)
    ys = [ln.get_ydata() for ln in fig2.axes[0].lines if ln.get_marker() == "o"]
    np.testing.assert_allclose(ys[0], -np.array(driver))
    assert any("not recorded" in t for t in _legend_texts(fig2.axes[0]))


def test_objective_map_markers_unclipped_and_visible():
    from optimize.report import plot_objective_map

    prob = _fake_problem()
    a0, a1 = np.linspace(0, 45, 6), np.linspace(0, 0.2, 5)
    P = np.array([[u, v] for u in a0 for v in a1])
    values = -(P[:, 1] + 0.001 * P[:, 0])
    violation = np.where(P[:, 0] < 40, 1.0, 0.0)
    fig = Figure()
    ax = fig.subplots()
    plot_objective_map(None, prob, (a0, a1), values, violation, _result([-0.2], x=(45.0, 0.2)), P[-1], ax=ax)
    lines = {ln.get_label(): ln for ln in ax.lines}
    star, cross = lines["optimum (gradient)"], lines["best feasible grid point"]
    assert not star.get_clip_on() and not cross.get_clip_on()  # the optimum at the corner is drawn whole
    assert matplotlib.colors.to_rgba(cross.get_markeredgecolor()) == (0, 0, 0, 1)  # black edge on any colour
    assert len(fig.axes[-1].get_ylabel()) < 50  # the colour bar's label is short
    _assert_units(fig)


def test_static_figure_accepts_axes():
    from jaxbeam.cli.static import figure

    z = np.linspace(0, 0.25, 5)
    result = {"span": {"z": z, "u0": 0 * z, "v0": z ** 2, "phi": z}, "model": "full", "theory": "shear-flow",
              "n_terms": 4, "design": "x", "load": dict(fx=0, fy=10, fz=0, mx=0, my=0, mz=0)}
    fig = Figure()
    axes = fig.subplots(2, 1)
    assert figure(result, ax=axes) is fig
    _assert_units(fig)


@pytest.mark.slow
def test_modal_truncation_keeps_all_modes_below_an_infinite_cutoff():
    from jaxbeam.control.closed_loop import gains
    from jaxbeam.control.response import impulse_response
    from jaxbeam.plotting import modal_truncation, sampling_cutoff
    from jaxbeam.structure import piezo
    from jaxbeam.structure.assembled import assemble_structure
    from jaxbeam.structure.discretisation import Discretisation

    b = jaxbeam.diamond_wing(30.0)
    s = assemble_structure(b, piezo.default_layout("diamond-wing"), discretisation=Discretisation(n_terms=4))
    t = np.linspace(0.0, 0.05, 101)
    r = impulse_response(s, t, law="velocity", g=gains(kv=0.05))
    d, rot = modal_truncation(s, r, np.inf)
    np.testing.assert_allclose(d, r.tip_deflection, rtol=1e-9, atol=1e-12 * np.max(np.abs(r.tip_deflection)))
    np.testing.assert_allclose(rot, r.tip_rotation, rtol=1e-9, atol=1e-12 * np.max(np.abs(r.tip_rotation)))
    d_cut, _ = modal_truncation(s, r, sampling_cutoff(t))
    assert np.all(np.isfinite(d_cut)) and not np.allclose(d_cut, 0.0)
