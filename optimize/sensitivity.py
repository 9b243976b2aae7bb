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
        outputs: output labels (numbered from 1, as modes are), e.g. ``frequencies_1``; output_values: their values.
        jacobian: ∂y/∂x (rows outputs, columns variables), SI per variable unit.
        normalised: ∂ln y/∂ln x (0 where undefined); normalised_defined: where x ≠ 0 and y ≠ 0.
        solver: the closed-loop solver of damping outputs (``None`` without them).
    """

    variables: list[str]
    values: np.ndarray
    outputs: list[str]
    output_values: np.ndarray
    jacobian: np.ndarray
    normalised: np.ndarray
    normalised_defined: np.ndarray
    solver: str | None = None

    def as_dict(self) -> dict:
        return {
            **({"solver": self.solver} if self.solver is not None else {}),
            "variables": dict(zip(self.variables, self.values.tolist())),
            "outputs": dict(zip(self.outputs, self.output_values.tolist())),
            "output_units": {o: output_unit(o) for o in self.outputs},
            "jacobian": {o: dict(zip(self.variables, row.tolist())) for o, row in zip(self.outputs, self.jacobian)},
            "normalised": {o: dict(zip(self.variables, row.tolist())) for o, row in zip(self.outputs, self.normalised)},
        }

    def select(self, outputs=None, variables=None) -> SensitivityTable:
        """The table restricted to ``outputs`` and ``variables``: exact labels (``damping_1``) or output families
        (``damping``: every ``damping_k``); ``ValueError`` naming an unknown one."""
        def pick(names, wanted, what, family):
            if wanted is None:
                return list(range(len(names)))
            idx = []
            for w in wanted:
                hit = [i for i, n in enumerate(names) if n == w or (family and n.rsplit("_", 1)[0] == w)]
                if not hit:
                    raise ValueError(f"unknown sensitivity {what} {w!r}; known: {names}")
                idx += [i for i in hit if i not in idx]
            return idx

        o = pick(self.outputs, outputs, "output", True)
        v = pick(self.variables, variables, "variable", False)
        return dataclasses.replace(
            self, variables=[self.variables[j] for j in v], values=self.values[v],
            outputs=[self.outputs[i] for i in o], output_values=self.output_values[o],
            jacobian=self.jacobian[np.ix_(o, v)], normalised=self.normalised[np.ix_(o, v)],
            normalised_defined=self.normalised_defined[np.ix_(o, v)],
        )

    def format(self, width: int = 10) -> str:
        """The normalised sensitivities d ln y / d ln x as text: one row per design variable (its value), one
        column per output, the outputs' values in the last row; '-' where undefined (x = 0 or y = 0)."""
        name_w = max(len("d ln y / d ln x"), *(len(v) for v in self.variables))
        val_w = 12
        cols = [short_label(o) for o in self.outputs]
        w = max(width, *(len(c) for c in cols)) if cols else width
        head = f"{'d ln y / d ln x':<{name_w}} {'value':>{val_w}}  " + " ".join(f"{c:>{w}}" for c in cols)
        lines = [head, "-" * len(head)]
        for j, (v, x) in enumerate(zip(self.variables, self.values)):
            cells = [f"{self.normalised[i, j]:>{w}.3g}" if self.normalised_defined[i, j] else f"{'-':>{w}}"
                     for i in range(len(cols))]
            lines.append(f"{v:<{name_w}} {x:>{val_w}.6g}  " + " ".join(cells))
        lines.append("-" * len(head))
        lines.append(f"{'y':<{name_w}} {'':>{val_w}}  " + " ".join(f"{y:>{w}.4g}" for y in self.output_values))
        lines.append(f"{'unit':<{name_w}} {'':>{val_w}}  " + " ".join(f"{output_unit(o):>{w}}" for o in self.outputs))
        return "\n".join(lines)

    def to_csv(self) -> str:
        """The table as CSV: one row per variable (``variable``, ``value``), one column per output with
        ∂ln y/∂ln x (empty where undefined) and one with ∂y/∂x (``d_<output>``, output unit per variable unit)."""
        import csv
        import io

        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        wr.writerow(["variable", "value", *(f"dln_{o}" for o in self.outputs), *(f"d_{o}" for o in self.outputs)])
        for j, (v, x) in enumerate(zip(self.variables, self.values)):
            norm = [repr(float(self.normalised[i, j])) if self.normalised_defined[i, j] else ""
                    for i in range(len(self.outputs))]
            wr.writerow([v, repr(float(x)), *norm, *(repr(float(self.jacobian[i, j])) for i in range(len(self.outputs)))])
        return buf.getvalue()


#: units of the outputs a sensitivity table differentiates (SI; damping factors are dimensionless)
OUTPUT_UNITS = {"frequencies": "rad/s", "damped_frequencies": "rad/s", "damping": "-", "mass": "kg", "tip_twist": "rad"}


#: short column names of the text table (the JSON and CSV keep the full labels)
SHORT_NAMES = {"frequencies": "omega", "damped_frequencies": "omega_d", "damping": "xi"}


def short_label(label: str) -> str:
    """``damped_frequencies_2`` → ``omega_d_2`` (text tables)."""
    base, _, k = label.rpartition("_")
    return f"{SHORT_NAMES[base]}_{k}" if base in SHORT_NAMES and k.isdigit() else label


def output_unit(label: str) -> str:
    """The unit of an output label (``frequencies_2`` → rad/s)."""
    base = label if label in OUTPUT_UNITS else label.rsplit("_", 1)[0]
    return OUTPUT_UNITS.get(base, "")


def _labels(out: Mapping, keys) -> list[str]:
    """One label per output entry, numbered from 1 as the modes are (``frequencies_1``, ``damping_2``)."""
    labels = []
    for k in keys:
        size = int(np.prod(out[k].shape))
        labels += [f"{k}_{i + 1}" if size > 1 else k for i in range(size)]
    return labels


def _flatten_outputs(out: Mapping[str, jax.Array], keys) -> tuple[jax.Array, list[str]]:
    return jnp.concatenate([jnp.atleast_1d(out[k]).ravel() for k in keys]), _labels(out, keys)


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
    labels = _labels(jax.eval_shape(model, {**fixed, **{n: x0[i] for i, n in enumerate(variables)}}), output_keys)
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


def design_sensitivity(design, n_terms: int | None = None, n_modes: int = 4, model: str | None = None,
                       variables=None, solver: str | None = None, theory: str | None = None) -> SensitivityTable:
    """:func:`sensitivity` of a loaded :class:`~jaxbeam.design.file.Design` with respect to ``variables`` (default
    every independent parameter, :func:`jaxbeam.design.parameters.independent_names`: per-ply angles and thicknesses,
    section size or vertices, span, host material constants and, with piezo layers, layer thicknesses and
    gains). Outputs: the ``n_modes`` lowest frequencies (rad/s) and, when the design has ``[piezo]``, the
    closed-loop damping factors and damped frequencies (rad/s) of those modes, by ``solver`` (default the
    design's ``[analysis] solver``, else ``"full"``: a single design gets the 2N-state reference, as
    ``jaxbeam closed-loop`` does)."""
    from jaxbeam.design.parameters import independent_names, parameters

    from .model import WingModel

    if solver is None:
        solver = design.solver.name if design.solver is not None else "full"
    wm = WingModel.from_design(design, n_frequencies=n_modes, n_terms=n_terms, model=model, solver=solver,
                               theory=theory)
    names = list(independent_names(design) if variables is None else variables)
    wm.check_names(names)
    vals = {p.name: p.value for p in parameters(design) if p.name in names}
    keys = ("frequencies",) + (("damping", "damped_frequencies") if wm.piezo else ())
    return dataclasses.replace(sensitivity(wm, vals, names, keys), solver=wm.solver if wm.piezo else None)
