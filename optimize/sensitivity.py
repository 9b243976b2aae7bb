r"""Sensitivity analysis: jacobians of chosen outputs with respect to every design variable.

For outputs y (e.g. frequencies in rad/s, damping factors) and design variables x the table holds

.. math::

    J_{ij} = \frac{\partial y_i}{\partial x_j},\qquad
    S_{ij} = \frac{\partial \ln y_i}{\partial \ln x_j} = J_{ij}\,\frac{x_j}{y_i},

the normalised (elasticity) form being unit free: S = 2 means a 1 % change of x_j moves y_i by 2 %.
A variable at zero (a ply angle of 0°, say) has no logarithmic sensitivity; its row is reported as NaN-free
``0`` there and flagged in ``normalised_defined``. :func:`finite_difference_check` compares J with
central differences.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping

import jax
import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass
class SensitivityTable:
    """Jacobian and normalised sensitivities at one design.

    Attributes:
        variables: design-variable names (columns); values: their values.
        outputs: output labels (rows), e.g. ``frequencies[0]``; output_values: their values.
        jacobian: ∂y/∂x (rows outputs, columns variables), SI per variable unit.
        normalised: ∂ln y/∂ln x (0 where undefined); normalised_defined: where x ≠ 0 and y ≠ 0.
    """

    variables: list[str]
    values: np.ndarray
    outputs: list[str]
    output_values: np.ndarray
    jacobian: np.ndarray
    normalised: np.ndarray
    normalised_defined: np.ndarray

    def as_dict(self) -> dict:
        return {
            "variables": dict(zip(self.variables, self.values.tolist())),
            "outputs": dict(zip(self.outputs, self.output_values.tolist())),
            "jacobian": {o: dict(zip(self.variables, row.tolist())) for o, row in zip(self.outputs, self.jacobian)},
            "normalised": {o: dict(zip(self.variables, row.tolist())) for o, row in zip(self.outputs, self.normalised)},
        }

    def format(self) -> str:
        w = max(len(o) for o in self.outputs)
        head = f"{'d ln y / d ln x':<{w}}  " + "  ".join(f"{v:>14}" for v in self.variables)
        rows = [head]
        for o, y, r in zip(self.outputs, self.output_values, self.normalised):
            rows.append(f"{o:<{w}}  " + "  ".join(f"{x:14.6g}" for x in r) + f"   (y = {y:.6g})")
        return "\n".join(rows)


def _flatten_outputs(out: Mapping[str, jax.Array], keys) -> tuple[jax.Array, list[str]]:
    parts, labels = [], []
    for k in keys:
        v = jnp.atleast_1d(out[k])
        parts.append(v)
        labels += [f"{k}[{i}]" if v.size > 1 else k for i in range(v.size)]
    return jnp.concatenate(parts), labels


def sensitivity(
    model: Callable[[dict], dict], values: Mapping[str, float], variables, output_keys=("frequencies",)
) -> SensitivityTable:
    """Jacobian (reverse mode) and normalised sensitivities of ``model(values)[output_keys]`` with respect
    to ``variables`` (names in ``values``); other entries of ``values`` are held fixed."""
    variables = list(variables)
    missing = [v for v in variables if v not in values]
    if missing:
        raise ValueError(f"sensitivity variable(s) {missing} have no value; given: {sorted(values)}")
    fixed = {k: jnp.asarray(v, jnp.float64) for k, v in values.items() if k not in variables}
    x0 = jnp.asarray([float(values[v]) for v in variables], jnp.float64)

    def f(x):
        vals = dict(fixed)
        vals.update({n: x[i] for i, n in enumerate(variables)})
        return _flatten_outputs(model(vals), output_keys)[0]

    fj = jax.jit(f)
    y = np.asarray(fj(x0))
    out0 = model({**fixed, **{n: x0[i] for i, n in enumerate(variables)}})
    labels = _flatten_outputs(out0, output_keys)[1]
    J = np.asarray(jax.jit(jax.jacrev(f))(x0))
    x = np.asarray(x0)
    defined = (np.abs(y)[:, None] > 0) & (np.abs(x)[None, :] > 0)
    S = np.where(defined, J * x[None, :] / np.where(np.abs(y) > 0, y, 1.0)[:, None], 0.0)
    return SensitivityTable(variables, x, labels, y, J, S, defined)


def finite_difference_check(
    model: Callable[[dict], dict], values: Mapping[str, float], variables, output_keys=("frequencies",), rel_step=1e-6
) -> np.ndarray:
    """Central-difference jacobian (same layout as :attr:`SensitivityTable.jacobian`)."""
    variables = list(variables)
    fixed = {k: v for k, v in values.items() if k not in variables}
    fj = jax.jit(lambda vals: _flatten_outputs(model(vals), output_keys)[0])
    cols = []
    for v in variables:
        x = float(values[v])
        h = rel_step * max(abs(x), 1.0)
        up = {**fixed, **{n: float(values[n]) for n in variables}}
        dn = dict(up)
        up[v], dn[v] = x + h, x - h
        cols.append((np.asarray(fj(up)) - np.asarray(fj(dn))) / (2 * h))
    return np.stack(cols, axis=1)


# --- sensitivities of a DESIGN.toml design ------------------------------------------------------------

MATERIAL_CONSTANTS = ("E1", "E2", "E3", "G12", "G13", "G23", "nu12", "nu13", "nu23", "rho")


def design_parametrization(design):
    """Every design variable of a loaded :class:`~jaxbeam.design.Design` (CUS laminate):

    per-ply angles ``ply_angle_k`` [deg], per-ply thicknesses ``ply_thickness_k`` [m], ``width`` and
    ``depth`` [m] (box, diamond) or vertex coordinates ``x_i``, ``y_i`` [m] (polygon), ``length`` [m] and
    the laminate material's constants (Pa, –, kg/m³; one value shared by the plies of that material).

    Returns ``(values: dict, build: values → Beam)``.
    """
    from jaxbeam.beam import Beam
    from jaxbeam.laminate import Laminate
    from jaxbeam.section import box_points, diamond_points

    b = design.beam
    lam = b.walls
    if not isinstance(lam, Laminate):
        raise ValueError("design sensitivities need one CUS laminate for all walls")
    shape = design.raw["section"]["shape"]
    n = lam.n_plies
    vals = {f"ply_angle_{k + 1}": float(np.rad2deg(lam.angles[k])) for k in range(n)}
    vals.update({f"ply_thickness_{k + 1}": float(lam.thicknesses[k]) for k in range(n)})
    if shape in ("box", "diamond"):
        vals["width"] = float(design.raw["section"]["width"])
        vals["depth"] = float(design.raw["section"]["depth"])
    else:
        for i, (x, y) in enumerate(np.asarray(b.points)):
            vals[f"x_{i + 1}"], vals[f"y_{i + 1}"] = float(x), float(y)
    vals["length"] = float(b.length)
    mat0 = jax.tree.map(lambda v: np.asarray(v)[0], lam.material)
    for c in MATERIAL_CONSTANTS:
        vals[c] = float(getattr(mat0, c))
    V = b.points.shape[0]

    def build(v):
        angles = jnp.deg2rad(jnp.stack([jnp.asarray(v[f"ply_angle_{k + 1}"]) for k in range(n)]))
        t = jnp.stack([jnp.asarray(v[f"ply_thickness_{k + 1}"]) for k in range(n)])
        mat = mat0.replace(**{c: jnp.asarray(v[c], jnp.float64) for c in MATERIAL_CONSTANTS}).stack(n)
        if shape == "box":
            pts = box_points(v["width"], v["depth"])
        elif shape == "diamond":
            pts = diamond_points(v["width"], v["depth"])
        else:
            pts = jnp.stack([jnp.stack([jnp.asarray(v[f"x_{i + 1}"]), jnp.asarray(v[f"y_{i + 1}"])]) for i in range(V)])
        return Beam(points=pts, walls=Laminate(angles, t, mat), length=jnp.asarray(v["length"], jnp.float64))

    return vals, build


def design_sensitivity(design, n_terms: int = 10, n_modes: int = 4) -> SensitivityTable:
    """:func:`sensitivity` of the ``n_modes`` lowest frequencies of a design w.r.t. every design variable."""
    import jaxbeam

    vals, build = design_parametrization(design)

    def model(v):
        return {"frequencies": jaxbeam.modes(build(v), n_terms=n_terms).frequencies[:n_modes]}

    return sensitivity(model, vals, list(vals), ("frequencies",))
