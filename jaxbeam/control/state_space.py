r"""The open-loop adaptive plant as a linear state-space system (A, B, C, D), its output-feedback gain K and
its LQR gain, for control toolboxes (python-control, MATLAB, Simulink) and one's own controller design.

**Coordinates.** The state is the physical Galerkin state x = (q, q̇) of the adaptive beam (host + piezo
plies): q (N,) are the Galerkin coefficients of the model's fields, blocks in the model's field order
(:data:`jaxbeam.structure.galerkin.MODELS`), each coefficient in its field's unit (m for u0, v0, w0, u_P, v_P;
rad for θx, θy, φ; the basis functions are dimensionless), q̇ the same per second. This is the x of eqs
4.37–4.41 and 4.65–4.67 (docs/theory.md §5), not the balanced modal state jaxbeam solves its eigenproblems in.

**Inputs** u (V): the actuator voltage of each channel that has a layer (``flap``, then ``chord``). With the
actuator field E3 = u / h_a, the layer's tip moment is M̃ = C_M u / h_a (eqs 4.1–4.3; C_M in N m per V/m, h_a
in m), and a tip moment acts on the Galerkin equations through the tip-rotation vector F = N_θ(L) (eqs
4.21–4.22, F as in docs/theory.md §5, taken positive along θ as in :mod:`jaxbeam.control.lqr`):

.. math::

    M\ddot q + K q = F\,S_a\,u,\qquad S_a = \mathrm{diag}(C_M / h_a)\ \ \text{(N m/V)}.

**Outputs** y (two rows per channel, in channel order): the sensor voltage V_S = C^S θ(L) = C^S Fᵀ q (eq 4.26,
C^S in V/rad; eqs 4.23–4.25 for the charge) and its rate V̇_S (V/s). So

.. math::

    A = \begin{bmatrix} 0 & I \\ -M^{-1}K & 0 \end{bmatrix},\quad
    B = \begin{bmatrix} 0 \\ M^{-1} F S_a \end{bmatrix},\quad
    C = \begin{bmatrix} S_s F^T & 0 \\ 0 & S_s F^T \end{bmatrix}\ \text{(rows interleaved per channel)},\quad
    D = 0,

with S_s = diag(C^S). **The K_p/K_v law** of eqs 4.27–4.32 is the static output feedback u = −K y with, per
channel i, K[i, (V_S,i, V̇_S,i)] = (K_p,i, K_v,i) (K_p dimensionless, K_v in s): since C11 = C_Mx C^S_x / h_a
(eqs 4.28–4.29),

.. math::

    A - B K C = \begin{bmatrix} 0 & I \\ -M^{-1}(K + F\,\mathrm{diag}(K_p C)\,F^T) &
    -M^{-1} F\,\mathrm{diag}(K_v C)\,F^T \end{bmatrix},

which is eq 4.35 with K_c of eq 4.36 (docs/theory.md §5) in state form, i.e.
:func:`jaxbeam.control.closed_loop.physical_state_matrix`: its eigenvalues λ = η ± iω_d (eq 4.44) and the
damping factors ξ = −η/|λ| (eq 4.45) are those of :func:`jaxbeam.control.closed_loop.closed_loop`.

**LQR** (sec. 4.5, eqs 4.70–4.76): with the weights Z = diag(αK, βM) (eq 4.71) on x and R = η Fᵀ K⁻¹ F
(eq 4.72) on the tip moments, the same cost on the voltages u is Q = Z and R_u = S_a R S_a. The state-feedback
gain u = −K_lqr x, K_lqr = R_u⁻¹ Bᵀ P with P the stabilizing solution of AᵀP + PA − P B R_u⁻¹ Bᵀ P + Q = 0
(eq 4.74, open-loop A), is K_lqr = S_a⁻¹ G with G the tip-moment gain of :func:`jaxbeam.control.lqr.lqr`
(solved there in balanced modal coordinates, and on the controllable subspace when a mode has no input:
then no stabilizing P of the full problem exists and ``control.lqr(A, B, Q, R)`` fails, while K_lqr leaves
those modes at their open-loop eigenvalues).

Units (SI; "unit" = the state's own, m or rad for q, m/s or rad/s for q̇): A's blocks are dimensionless (q̇ = q̇)
and 1/s² (q̈ per q); B in unit/(s² V); C in V per unit (the V_S rows on q, the V̇_S rows, in V/s, on q̇); K
dimensionless (K_p, V/V) and s (K_v); K_lqr in V per unit; Q in J per unit² (xᵀQx in J); R in J/V² (uᵀRu in J).
"""

from __future__ import annotations

import os
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam._pytree import pytree_dataclass, static_field
from jaxbeam._validation import concrete
from jaxbeam.control.closed_loop import Gains, check_gains
from jaxbeam.control.closed_loop import gains as _make_gains
from jaxbeam.control.lqr import ControllableStructure, LQRWeights, _lqr_core, controllable_structure, lqr_weights
from jaxbeam.structure.assembled import Structure, assemble_structure
from jaxbeam.structure.beam import Beam
from jaxbeam.structure.discretisation import DEFAULT_N_TERMS, Discretisation
from jaxbeam.structure.galerkin import get_model
from jaxbeam.structure.piezo import CHANNELS
from jaxbeam.structure.section import DEFAULT_THEORY

#: the unit of each field's Galerkin coefficients (f = Nᵀq, N dimensionless)
FIELD_UNITS = {"u0": "m", "v0": "m", "w0": "m", "u_P": "m", "v_P": "m", "theta_x": "rad", "theta_y": "rad",
               "phi": "rad"}
#: python-control is an optional dependency
INSTALL_HINT = "pip install 'jaxbeam[control]'"
#: the arrays of :meth:`StateSpace.save_npz`
_MATRICES = ("A", "B", "C", "D", "K", "K_lqr", "Q", "R")
_NAMES = ("input_names", "input_units", "output_names", "output_units", "state_names", "state_units")


@pytree_dataclass
class StateSpace:
    """The open-loop adaptive plant ẋ = A x + B u, y = C x + D u in physical Galerkin coordinates x = (q, q̇),
    with its feedback gains (module docstring for the equations; docs/theory.md §5).

    Attributes:
        A: (2N, 2N) state matrix [[0, I], [−M⁻¹K, 0]] (eqs 4.37–4.41 at zero gain; blocks dimensionless and
            1/s²).
        B: (2N, m) input matrix [0; M⁻¹ F diag(C_M/h_a)]: inputs the m channels' actuator voltages, V.
        C: (2m, 2N) output matrix: per channel the sensor voltage V_S = C^S Fᵀq (eq 4.26), V, then its rate V̇_S,
            V/s.
        D: (2m, m) zeros.
        K: (m, 2m) output-feedback gain of the K_p/K_v law, u = −K y (K_p dimensionless, K_v in s): the
            closed loop is ẋ = (A − B K C) x, eq 4.35.
        K_lqr: (m, 2N) LQR state-feedback gain, u = −K_lqr x (eqs 4.74–4.76), V per state unit.
        Q: (2N, 2N) LQR state weight diag(αK, βM) (eq 4.71).
        R: (m, m) LQR input weight on the voltages, diag(C_M/h_a) η FᵀK⁻¹F diag(C_M/h_a) (eq 4.72), J/V².
        lqr_weights: the :class:`~jaxbeam.control.lqr.LQRWeights` (α, β, η) behind Q and R.
        channels: the input channels (names from :data:`~jaxbeam.structure.piezo.CHANNELS`).
        input_names, output_names, state_names: signal names; input_units, output_units, state_units: their
            SI units.
    """

    A: jax.Array
    B: jax.Array
    C: jax.Array
    D: jax.Array
    K: jax.Array
    K_lqr: jax.Array
    Q: jax.Array
    R: jax.Array
    lqr_weights: LQRWeights
    channels: tuple[str, ...] = static_field()
    input_names: tuple[str, ...] = static_field()
    input_units: tuple[str, ...] = static_field()
    output_names: tuple[str, ...] = static_field()
    output_units: tuple[str, ...] = static_field()
    state_names: tuple[str, ...] = static_field()
    state_units: tuple[str, ...] = static_field()

    def __check_init__(self):
        _check_shapes(self)

    @property
    def n_states(self) -> int:
        return int(self.A.shape[0])

    @property
    def n_inputs(self) -> int:
        return int(self.B.shape[1])

    @property
    def n_outputs(self) -> int:
        return int(self.C.shape[0])

    def closed_loop_matrix(self):
        """A − B K C: the state matrix of the K_p/K_v closed loop (eq 4.35 in the form of eq 4.38; its damping block
        −M⁻¹K_v K_c in 1/s)."""
        return self.A - self.B @ (self.K @ self.C)

    def lqr_closed_loop_matrix(self):
        """A − B K_lqr: the state matrix under the LQR law u = −K_lqr x (eq 4.76)."""
        return self.A - self.B @ self.K_lqr

    def to_control(self, name: str | None = None):
        """The open-loop plant as a ``control.StateSpace`` (python-control ≥ 0.10, continuous time) with this
        object's signal names. ImportError naming ``pip install 'jaxbeam[control]'`` when python-control is
        absent."""
        control = import_control()
        kw = {} if name is None else {"name": name}
        return control.StateSpace(*(np.asarray(getattr(self, k), np.float64) for k in ("A", "B", "C", "D")),
                                   inputs=list(self.input_names), outputs=list(self.output_names),
                                   states=list(self.state_names), **kw)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every field as numpy arrays (the contents of :meth:`save_npz`): the matrices, ``lqr_weights`` =
        (α, β, η), ``channels`` and the names and units (unicode arrays)."""
        out = {k: np.asarray(getattr(self, k), np.float64) for k in _MATRICES}
        w = self.lqr_weights
        out["lqr_weights"] = np.array([float(w.alpha), float(w.beta), float(w.eta)])
        out["channels"] = np.array(self.channels, dtype=str)
        out.update({k: np.array(getattr(self, k), dtype=str) for k in _NAMES})
        return out

    def save_npz(self, path) -> None:
        """Write A, B, C, D, K, K_lqr, Q, R, ``lqr_weights`` (α, β, η), ``channels`` and the names and units
        (:meth:`arrays`) to an ``.npz`` file at ``path`` exactly (no suffix added): to a temporary file in the
        same folder, then ``os.replace``, so a reader never sees a partial file. Readable with
        ``numpy.load(path)`` (no pickles) and :meth:`load_npz`. OSError when the folder is not writable."""
        from jaxbeam.io.atomic import atomic_write_npz

        atomic_write_npz(path, **self.arrays())

    @classmethod
    def load_npz(cls, path) -> StateSpace:
        """Read a file written by :meth:`save_npz` (numpy arrays)."""
        with np.load(os.fspath(path), allow_pickle=False) as z:
            missing = [k for k in (*_MATRICES, *_NAMES, "lqr_weights", "channels") if k not in z.files]
            if missing:
                raise ValueError(f"{os.fspath(path)}: not a jaxbeam state-space file (missing {missing})")
            mats = {k: np.array(z[k], np.float64) for k in _MATRICES}
            names = {k: tuple(str(v) for v in z[k]) for k in (*_NAMES, "channels")}
            a, b, e = (float(v) for v in z["lqr_weights"])
        return cls(**mats, lqr_weights=lqr_weights(a, b, e), **names)


def import_control():
    """``import control`` (python-control), or an ImportError that says how to install it."""
    try:
        import control
    except ImportError as err:
        raise ImportError(f"python-control is needed for this (jaxbeam's optional 'control' extra): {INSTALL_HINT}"
                          ) from err
    return control


def _check_shapes(ss: StateSpace) -> None:
    """ValueError naming the field whose shape does not fit A, B, C (static shapes: works on tracers too)."""
    A = ss.A
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"A has shape {tuple(A.shape)}: it must be square (2N, 2N)")
    n = A.shape[0]
    m = ss.B.shape[1] if ss.B.ndim == 2 else -1
    p = ss.C.shape[0] if ss.C.ndim == 2 else -1
    want = {"B": (n, m), "C": (p, n), "D": (p, m), "K": (m, p), "K_lqr": (m, n), "Q": (n, n), "R": (m, m)}
    for k, shape in want.items():
        got = tuple(getattr(ss, k).shape)
        if got != shape or min(shape) < 0:
            raise ValueError(f"{k} has shape {got}; with A {tuple(A.shape)}, B {tuple(ss.B.shape)} and C "
                             f"{tuple(ss.C.shape)} it must be {shape}")
    for k, size in (("channels", m), ("input_names", m), ("input_units", m), ("output_names", p),
                    ("output_units", p), ("state_names", n), ("state_units", n)):
        v = getattr(ss, k)
        if not isinstance(v, tuple) or len(v) != size or not all(isinstance(s, str) for s in v):
            raise ValueError(f"{k}={v!r} must be a tuple of {size} strings")


def signal_names(model: str, n_terms: int, channels) -> dict[str, tuple[str, ...]]:
    """Names and SI units of the inputs, outputs and states of a model's state space (see :class:`StateSpace`).

    States ``{field}_{k}`` (k = 1 … n_terms, the Galerkin coefficient of N_k) then ``{field}_{k}_dot``;
    inputs ``{channel}_actuator_voltage``; outputs ``{channel}_sensor_voltage`` and ``…_rate`` per channel."""
    fields = get_model(model).field_names
    q = [(f"{f}_{k}", FIELD_UNITS[f]) for f in fields for k in range(1, n_terms + 1)]
    states = q + [(f"{n}_dot", f"{u}/s") for n, u in q]
    outputs = [o for c in channels for o in ((f"{c}_sensor_voltage", "V"), (f"{c}_sensor_voltage_rate", "V/s"))]
    return dict(
        input_names=tuple(f"{c}_actuator_voltage" for c in channels), input_units=("V",) * len(channels),
        output_names=tuple(n for n, _ in outputs), output_units=tuple(u for _, u in outputs),
        state_names=tuple(n for n, _ in states), state_units=tuple(u for _, u in states),
    )


def state_space_of_system(sys: Structure, g: Gains, weights: LQRWeights, structure: ControllableStructure):
    """(A, B, C, D, K, K_lqr, Q, R) of an assembled structure (jit/vmap/grad-able; ``structure`` static, from
    :func:`jaxbeam.control.lqr.controllable_structure` on the concrete design: its ``inputs`` are the
    channels). Equations in the module docstring."""
    idx = jnp.array(structure.inputs)
    m = len(structure.inputs)
    N = sys.M.shape[0]
    F = sys.F[:, idx]
    cc = sys.coefficients
    s_act = cc.moment[idx] / cc.thickness[idx]  # N m/V: M̃ = C_M u / h_a (eqs 4.1–4.3)
    s_sen = cc.sensor[idx]  # V/rad: V_S = C^S θ(L) (eq 4.26)
    Z = jnp.zeros((N, N))
    A = jnp.block([[Z, jnp.eye(N)], [-jnp.linalg.solve(sys.M, sys.K), Z]])
    B = jnp.concatenate([jnp.zeros((N, m)), jnp.linalg.solve(sys.M, F) * s_act[None, :]], axis=0)
    Cq = (F * s_sen[None, :]).T  # (m, N)
    zq = jnp.zeros_like(Cq)
    C = jnp.stack([jnp.concatenate([Cq, zq], axis=1), jnp.concatenate([zq, Cq], axis=1)], axis=1).reshape(2 * m, 2 * N)
    D = jnp.zeros((2 * m, m))
    rows = jnp.arange(m)
    Kfb = jnp.zeros((m, 2 * m)).at[rows, 2 * rows].set(g.kp[idx]).at[rows, 2 * rows + 1].set(g.kv[idx])
    G = _lqr_core(sys, weights, structure, 1).gain  # tip-moment gain (N m per state unit), u_M = −G x
    K_lqr = G / s_act[:, None]
    Q = jnp.block([[weights.alpha * sys.K, Z], [Z, weights.beta * sys.M]])
    R = weights.eta * s_act[:, None] * (F.T @ jnp.linalg.solve(sys.K, F)) * s_act[None, :]
    return A, B, C, D, Kfb, K_lqr, Q, 0.5 * (R + R.T)


@partial(jax.jit, static_argnames=("structure",))
def _state_space_jit(sys, g, weights, structure):
    return state_space_of_system(sys, g, weights, structure)


def _structure_of_args(design, layout, n_terms, model, n_gauss, theory, discretisation, check):
    """(structure, design's gains or None, design's LQR weights or None) of the accepted call forms."""
    from jaxbeam.design.file import Design

    if isinstance(design, Structure):
        if layout is not None:
            raise ValueError("state_space(structure, gains): the structure already holds its piezo layers")
        return design, None, None
    if isinstance(design, Design):
        if layout is not None:
            raise ValueError("state_space(design, gains): a Design carries its own [piezo] layout")
        if design.piezo is None:
            raise ValueError(f"design {design.source!r} has no [piezo] table: a state space needs piezo layers")
        s = assemble_structure(design, discretisation=discretisation, check=check)
        lq = design.control.lqr if design.control is not None else None
        return s, design.gains(), lq
    if isinstance(design, Beam):
        if layout is None:
            raise ValueError("state_space(beam, layout, gains): a bare beam needs its piezo layout")
        disc = discretisation or Discretisation(model, n_terms, n_gauss, theory)
        return assemble_structure(design, layout, discretisation=disc, check=check), None, None
    raise ValueError(f"design={design!r} must be a jaxbeam Structure, Design or Beam (with its layout)")


def state_space(
    design,
    layout=None,
    gains: Gains | None = None,
    *,
    weights: LQRWeights | None = None,
    n_terms: int = DEFAULT_N_TERMS,
    model: str = "shearable",
    n_gauss: int = 2,
    theory: str = DEFAULT_THEORY,
    discretisation: Discretisation | None = None,
    check: bool = True,
) -> StateSpace:
    """The open-loop adaptive plant in state-space form with its K_p/K_v and LQR gains (:class:`StateSpace`;
    equations and units in the module docstring, docs/theory.md §5).

    Call forms, as :func:`~jaxbeam.control.closed_loop.closed_loop`: ``state_space(structure, gains)`` on an
    assembled :class:`~jaxbeam.structure.assembled.Structure`; ``state_space(design)`` on a
    :class:`~jaxbeam.design.file.Design` with a ``[piezo]`` table (its ``[control]`` gains and LQR weights and
    its ``[analysis]`` discretisation unless given); ``state_space(beam, layout, gains, n_terms=…, model=…)`` on
    a host beam and its :class:`~jaxbeam.structure.piezo.PiezoLayout`.

    Args:
        gains: :class:`~jaxbeam.control.closed_loop.Gains` of the K_p/K_v law (→ ``K``); default the design's,
            else zero.
        weights: :class:`~jaxbeam.control.lqr.LQRWeights` (α, β, η) of the LQR cost (→ ``Q``, ``R``,
            ``K_lqr``); default the design's ``[control.lqr]``, else α = β = η = 1.
        n_terms, model, n_gauss, theory: the discretisation of the beam + layout form; ``discretisation``
            overrides them (and a Design's ``[analysis]``).
        check: validate the concrete inputs first.

    The inputs are the channels that have a layer (``flap``, ``chord``, in that order). ``eig(A − B K C)`` are
    the closed-loop eigenvalues of :func:`~jaxbeam.control.closed_loop.closed_loop` (``all_eigenvalues``) and
    ``K_lqr`` is ``control.lqr(A, B, Q, R)``'s gain where the plant is fully controllable.
    """
    if isinstance(layout, Gains) and gains is None:
        layout, gains = None, layout
    sys, g0, w0 = _structure_of_args(design, layout, n_terms, model, n_gauss, theory, discretisation, check)
    g = gains if gains is not None else (g0 if g0 is not None else _make_gains())
    w = weights if weights is not None else (w0 if w0 is not None else lqr_weights())
    if not isinstance(g, Gains):
        raise ValueError(f"gains={g!r} must be jaxbeam.Gains (jaxbeam.gains(kp=…, kv=…))")
    if not isinstance(w, LQRWeights):
        raise ValueError(f"weights={w!r} must be jaxbeam.LQRWeights (jaxbeam.lqr_weights(alpha=…, beta=…, eta=…))")
    if check:
        check_gains(g)
        lqr_weights(w.alpha, w.beta, w.eta)  # the same checks as its constructor
    present = concrete(sys.coefficients.present)
    if present is None:
        raise ValueError("state_space needs a concrete structure (it finds the controllable modes with numpy); "
                         "inside jit/grad call state_space_of_system with a ControllableStructure")
    if not np.any(present > 0):
        raise ValueError("the structure has no piezo layers: a state space needs at least one channel")
    structure = controllable_structure(sys)  # inputs = the channels with a layer
    chans = tuple(CHANNELS[i] for i in structure.inputs)
    moment = concrete(sys.coefficients.moment)
    for i, c in zip(structure.inputs, chans):
        if moment is not None and not (np.isfinite(moment[i]) and moment[i] != 0):
            raise ValueError(f"channel {c!r}: actuator moment coefficient C_M = {moment[i]!r} N m/(V/m): the voltage "
                             "input has no authority (K_lqr = R⁻¹BᵀP needs C_M ≠ 0)")
    A, B, C, D, Kfb, K_lqr, Q, R = _state_space_jit(sys, g, w, structure)
    disc = sys.discretisation
    return StateSpace(A=A, B=B, C=C, D=D, K=Kfb, K_lqr=K_lqr, Q=Q, R=R, lqr_weights=w, channels=chans,
                      **signal_names(disc.model, disc.n_terms, chans))


__all__ = ["StateSpace", "state_space", "state_space_of_system", "signal_names", "import_control", "FIELD_UNITS"]
