r"""The assembled structure: one design + one discretisation → M, K, tip vectors, C11/C22 and mass.

This is the hub every analysis works on. Build it once,

.. code-block:: python

    s = jaxbeam.assemble_structure(design)                 # a Design (DESIGN.toml), or (beam, layout)
    s.modes(); s.closed_loop(g, solver="reduced"); s.lqr(w)
    s.impulse_response(t, law="velocity", g=g); s.static_response(jaxbeam.TipLoad(fy=10.0))

and every analysis is one function of it: the methods are the analyses of :mod:`jaxbeam.dynamics.modes`,
:mod:`jaxbeam.control.closed_loop` (full or reduced: an option), :mod:`jaxbeam.control.lqr`, :mod:`jaxbeam.control.response` and
:mod:`jaxbeam.dynamics.static`, which also accept the structure as their first argument (the methods import them
lazily, as a facade: this module itself depends on the structure layer only). :class:`Structure` is a frozen pytree: M, K, F, C, the mass and the
span are array leaves (jit, vmap and grad pass through it), the :class:`~jaxbeam.structure.discretisation.Discretisation`
is static.

Contents (docs/theory.md §3, §5): the Galerkin mass and stiffness of host + piezo plies (eqs 3.36–3.37,
N×N, N = fields × n_terms), the tip-rotation vectors F = [N_θx(L), N_θy(L)] (N×2: θx(L) = F_xᵀq), the
channel constants C = (C11, C22) in N m/rad (eqs 4.28–4.29; zero for a channel without a layer, and for a
structure without piezo layers), and the total mass b1·L in kg.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxbeam._pytree import pytree_dataclass, static_field
from jaxbeam.structure.beam import Beam, check_beam
from jaxbeam.structure.discretisation import Discretisation
from jaxbeam.structure.galerkin import assemble, get_model
from jaxbeam.structure.piezo import (
    ChannelCoefficients,
    PiezoLayout,
    adaptive_beam,
    channel_coefficients,
    check_layout,
    tip_rotation_vectors,
)
from jaxbeam.structure.section import section_properties
from jaxbeam.structure.shear_flow import model_stiffness


@pytree_dataclass
class Structure:
    """Galerkin matrices of a beam (with its piezo plies, if any) and its control inputs.

    Attributes:
        M, K: mass and stiffness (N×N), eqs 3.36–3.37, in the model's Galerkin coordinates q.
        F: tip-rotation vectors [F_x, F_y] (N×2): θx(L) = F_xᵀq, θy(L) = F_yᵀq (zero for a model without
            bending rotations).
        c: (C11, C22), N m/rad; zero for a channel without a layer.
        coefficients: the :class:`~jaxbeam.structure.piezo.ChannelCoefficients` (actuator, sensor, thickness, present).
        length: span L, m.
        mass: total mass of host and piezo plies b1·L, kg.
        discretisation: the static :class:`~jaxbeam.structure.discretisation.Discretisation` (model, n_terms, n_gauss).
    """

    M: jax.Array
    K: jax.Array
    F: jax.Array
    c: jax.Array
    coefficients: ChannelCoefficients
    length: jax.Array
    mass: jax.Array
    discretisation: Discretisation = static_field(default=Discretisation())

    @property
    def Kc(self) -> jax.Array:
        """Control matrix K_C = C11 F_x F_xᵀ + C22 F_y F_yᵀ (eq 4.36 restored, docs/theory.md §5)."""
        return (self.F * self.c[None, :]) @ self.F.T

    @property
    def model(self) -> str:
        return self.discretisation.model

    @property
    def n_terms(self) -> int:
        return self.discretisation.n_terms


    # --- the analyses (facade over the analysis modules) ----------------------------------------------

    def modes(self):
        """Natural frequencies and modes (:func:`jaxbeam.dynamics.modes.modes`)."""
        from jaxbeam.dynamics.modes import modes

        return modes(self)

    def closed_loop(self, g=None, *, n_modes: int = 6, solver: str = "full", retained_modes: int | None = None,
                    static_orders: int | None = None, check: bool = True):
        """Closed-loop eigenvalues, damped frequencies and damping (:func:`jaxbeam.control.closed_loop.closed_loop`);
        ``solver="reduced"`` for the reduced model."""
        from jaxbeam.control.closed_loop import closed_loop

        return closed_loop(self, g, n_modes=n_modes, solver=solver, retained_modes=retained_modes,
                           static_orders=static_orders, check=check)

    def lqr(self, weights=None, *, n_modes: int = 6, structure=None):
        """Optimal LQR boundary-moment control (:func:`jaxbeam.control.lqr.lqr`)."""
        from jaxbeam.control.lqr import lqr

        return lqr(self, weights, n_modes=n_modes, structure=structure)

    def impulse_response(self, t, *, law: str = "none", g=None, weights=None, direction: str = "flap"):
        """Tip impulse response (:func:`jaxbeam.control.response.impulse_response`)."""
        from jaxbeam.control.response import impulse_response

        return impulse_response(self, t, law=law, g=g, weights=weights, direction=direction)

    def static_response(self, load):
        """Static tip-load response and tip flexibility (:func:`jaxbeam.dynamics.static.static_response`)."""
        from jaxbeam.dynamics.static import static_response

        return static_response(self, load)


def _has_rotations(model: str) -> bool:
    from jaxbeam.structure.galerkin import TX, TY

    spec = get_model(model)
    present = {e[0] for e in spec.velocities}
    return TX in present and TY in present


def structure_of(beam: Beam, layout: PiezoLayout | None, disc: Discretisation) -> Structure:
    """The traceable body of :func:`assemble_structure` (no checks: validate the concrete design first)."""
    model, n, ng = disc.model, disc.n_terms, disc.n_gauss
    ab = beam if layout is None else adaptive_beam(beam, layout)
    sec = section_properties(ab.points, ab.walls, n_gauss=ng, theory=disc.theory)  # once: M, K, channels, mass
    M, K = assemble(model_stiffness(sec.a, model, disc.theory), sec.mu, ab.length, model, n)
    N = M.shape[0]
    F = tip_rotation_vectors(model, n, beam.length) if _has_rotations(model) else jnp.zeros((N, 2))
    if layout is None:
        z = jnp.zeros(2)
        cc = ChannelCoefficients(c=z, moment=z, sensor=z, thickness=jnp.ones(2), present=z)
    else:
        cc = channel_coefficients(beam, layout, n_gauss=ng, section=sec)
    return Structure(M=M, K=K, F=F, c=cc.c, coefficients=cc, length=beam.length, mass=sec.b[0] * ab.length,
                     discretisation=disc)


_structure_jit = jax.jit(structure_of, static_argnames=("disc",))


def check_structure_inputs(beam: Beam, layout: PiezoLayout | None, disc: Discretisation) -> None:
    """Every check on a concrete design before assembly (no-op for traced leaves)."""
    check_beam(beam, disc.n_gauss)
    if layout is not None:
        if not _has_rotations(disc.model):
            raise ValueError(
                f"model {disc.model!r} has no bending rotations: piezo boundary-moment control needs the "
                "'shearable', 'unshearable' or 'full' model"
            )
        check_layout(layout, beam)
        check_beam(adaptive_beam(beam, layout), disc.n_gauss)


def assemble_structure(
    design, layout: PiezoLayout | None = None, *, discretisation: Discretisation | None = None, check: bool = True,
    piezo: bool = True,
) -> Structure:
    """Assemble the :class:`Structure` of a design.

    Args:
        design: a :class:`~jaxbeam.design.file.Design` (its ``[piezo]`` layout and ``[analysis]`` discretisation are
            used) or a :class:`~jaxbeam.structure.beam.Beam` (then ``layout`` gives the piezo layers, if any).
        layout: piezo layers of a bare beam (``None``: none). Not allowed with a Design (it carries its own).
        discretisation: model, n_terms, n_gauss; default the design's ``[analysis]``, else
            :class:`~jaxbeam.structure.discretisation.Discretisation` () (shearable, 10 terms, 2 Gauss points).
        check: validate the concrete design first (skip inside your own jit/vmap/grad, where values are
            tracers and the checks do nothing anyway).
        piezo: with a Design, include its piezo layers (``False``: the bare host structure).

    Jit-compiled (one compilation per pytree structure and discretisation); traceable, so it may be called
    inside a user's ``jax.jit``/``vmap``/``grad``.
    """
    if isinstance(design, Beam):
        beam, disc = design, discretisation or Discretisation()
    else:
        if layout is not None:
            raise ValueError("a Design carries its own [piezo] layout; pass layout only with a bare Beam")
        beam, layout = design.beam, (design.piezo if piezo else None)
        disc = discretisation or design.analysis or Discretisation()
    if not isinstance(disc, Discretisation):
        raise ValueError(f"discretisation={disc!r} must be a jaxbeam.Discretisation")
    if check:
        check_structure_inputs(beam, layout, disc)
    return _structure_jit(beam, layout, disc)


__all__ = ["Structure", "assemble_structure", "structure_of", "check_structure_inputs"]
