"""Benchmarks of the closed-loop forward and gradient paths (run ``python -m benchmarks [--quick] [--json]``).

This module holds the benchmark problem shared by the runner and its worker processes: the random design
family, the jaxbeam pipelines (reduced forward, full reference, eigh-only bound, gradient) and the
smooth-min objective. Import :mod:`jaxbeam` first (float64 and the PJRT_NPROC guard, docs/theory.md §8).

Design vector x = (ply angle θ [deg], K_v [s], width [m], depth [m], span L [m], host wall thickness
h [m]): a diamond (rhombus) mid-line, [θ]6 graphite-epoxy CUS walls (Table 3.1), two full-span outer 1 mm
PZT-4 layers (flap and chord channels), velocity feedback K_v on both channels, K_p = 0.

The **tailoring family** (:data:`TAILOR_VARIABLES`, ten variables, for the value-and-gradient comparison):
the nominal 0.254 m × 0.254 m diamond with its own [θ_i]6 host lay-up and thickness h_i in each of the four
walls (wall i from corner i to i + 1, corners (w/2, 0), (0, d/2), (−w/2, 0), (0, −d/2)), K_v and span L;
x = (θ_1 … θ_4 [deg], h_1 … h_4 [m], K_v [s], L [m]).
"""

from __future__ import annotations

from functools import cache

import jax
import jax.numpy as jnp
import numpy as np

import jaxbeam  # noqa: F401  (float64 and PJRT_NPROC=1, before any computation)
from jaxbeam.cases.examples import uniform_laminate
from jaxbeam.control.closed_loop import Gains, adaptive_system, closed_loop_of_system
from jaxbeam.control.reduced import (
    mass_normal_system,
    modal_inputs,
    reduced_closed_loop_of_modes,
    reduced_state_matrix_of_modes,
)
from jaxbeam.structure.beam import Beam
from jaxbeam.structure.materials import GRAPHITE_EPOXY_TABLE_3_1
from jaxbeam.structure.piezo import piezo_layer, piezo_layout

VARIABLES = ("ply_angle_deg", "kv_s", "width_m", "depth_m", "length_m", "thickness_m")
#: sampling ranges. θ ≤ 50°: with the default sensor (eq 4.23, span strain only) C11, C22 change sign
#: near 53°–69° on this section (the loop then has positive velocity feedback and is unstable).
#: K_v is log-uniform up to 0.5 s, about 5× the first mode's optimum (≈ 0.1 s at the nominal diamond).
BOUNDS = {
    "ply_angle_deg": (0.0, 50.0),
    "kv_s": (0.005, 0.5),
    "width_m": (0.15, 0.35),
    "depth_m": (0.15, 0.35),
    "length_m": (1.5, 3.0),
    "thickness_m": (0.006, 0.014),
}
#: the nominal §3.4 diamond (exact double frequencies) at θ = 30°, K_v = 0.05 s
NOMINAL = np.array([30.0, 0.05, 0.254, 0.254, 2.032, 0.01])
PIEZO_THICKNESS = 1e-3
N_KEEP = 3  # damping factors reported per design
SMOOTH_MIN_TEMPERATURE = 0.01

#: the tailoring family (module docstring): per-wall ply angles and thicknesses, K_v, span
TAILOR_VARIABLES = tuple(f"ply_angle_{i}_deg" for i in range(1, 5)) + tuple(f"thickness_{i}_m" for i in range(1, 5)) + (
    "kv_s", "length_m")
TAILOR_BOUNDS = {
    **{f"ply_angle_{i}_deg": BOUNDS["ply_angle_deg"] for i in range(1, 5)},
    **{f"thickness_{i}_m": BOUNDS["thickness_m"] for i in range(1, 5)},
    "kv_s": BOUNDS["kv_s"], "length_m": BOUNDS["length_m"],
}
TAILOR_WIDTH, TAILOR_DEPTH = float(NOMINAL[2]), float(NOMINAL[3])
#: the nominal design of the tailoring family: the same beam as :data:`NOMINAL`
TAILOR_NOMINAL = np.array([NOMINAL[0]] * 4 + [NOMINAL[5]] * 4 + [NOMINAL[1], NOMINAL[4]])

LAYOUT = piezo_layout([piezo_layer("flap", PIEZO_THICKNESS, "PZT-4"), piezo_layer("chord", PIEZO_THICKNESS, "PZT-4")])


def sample_designs(n: int, seed: int = 0, *, include_nominal: bool = True, tailoring: bool = False) -> np.ndarray:
    """``n`` random designs (n, 6), or (n, 10) of the tailoring family; K_v log-uniform, the rest uniform;
    row 0 the nominal diamond."""
    rng = np.random.default_rng(seed)
    names, bounds = (TAILOR_VARIABLES, TAILOR_BOUNDS) if tailoring else (VARIABLES, BOUNDS)
    cols = []
    for name in names:
        lo, hi = bounds[name]
        if name == "kv_s":
            cols.append(np.exp(rng.uniform(np.log(lo), np.log(hi), n)))
        else:
            cols.append(rng.uniform(lo, hi, n))
    X = np.stack(cols, axis=1)
    if include_nominal and n > 0:
        X[0] = TAILOR_NOMINAL if tailoring else NOMINAL
    return X


def _diamond(width, depth):
    w, d = 0.5 * width, 0.5 * depth
    z = jnp.zeros_like(w)
    return jnp.stack([jnp.stack([w, z]), jnp.stack([z, d]), jnp.stack([-w, z]), jnp.stack([z, -d])])


def _gains(kv):
    return Gains(kp=jnp.zeros(2), kv=jnp.stack([kv, kv]))


def design(x):
    """(beam, gains) of one design vector (traceable)."""
    theta, kv, width, depth, length, h = (x[i] for i in range(6))
    lam = uniform_laminate(theta, h, GRAPHITE_EPOXY_TABLE_3_1)
    beam = Beam(points=_diamond(width, depth), walls=lam, length=length)
    return beam, _gains(kv)


def tailoring_design(x):
    """(beam, gains) of one tailoring-family design vector (traceable): one laminate per wall."""
    walls = tuple(uniform_laminate(x[i], x[4 + i], GRAPHITE_EPOXY_TABLE_3_1) for i in range(4))
    pts = _diamond(jnp.asarray(TAILOR_WIDTH), jnp.asarray(TAILOR_DEPTH))
    return Beam(points=pts, walls=walls, length=x[9]), _gains(x[8])


def forward_one(x, n_terms: int, n_modes: int, n_static: int, family=design):
    """Reduced closed loop: damping factors of the N_KEEP lowest modes, (N_KEEP,)."""
    beam, g = family(x)
    lam, B, c = modal_inputs(beam, LAYOUT, n_terms=n_terms)
    return reduced_closed_loop_of_modes(lam, B, c, g, n_modes=n_modes, n_keep=N_KEEP, n_static=n_static).damping


def full_one(x, n_terms: int, family=design):
    """Full 2N-state reference (:func:`jaxbeam.control.closed_loop.closed_loop_of_system` on jaxbeam's own
    :func:`~jaxbeam.control.closed_loop.adaptive_system`)."""
    beam, g = family(x)
    sys = adaptive_system(beam, LAYOUT, n_terms=n_terms)
    return closed_loop_of_system(sys, g, N_KEEP).damping


def smooth_min(v, tau=SMOOTH_MIN_TEMPERATURE):
    """−τ log Σ exp(−v/τ): a smooth, symmetric minimum (finite gradients at a degenerate pair)."""
    return -tau * jax.scipy.special.logsumexp(-v / tau)


def objective_one(x, n_terms: int, n_modes: int, n_static: int, family=design):
    """Smooth minimum of the first two damping factors (to maximise)."""
    return smooth_min(forward_one(x, n_terms, n_modes, n_static, family)[:2])


def matrices_one(x, n_terms: int):
    """Design → K̃, S⁻¹F, (C11, C22) (:func:`jaxbeam.control.reduced.mass_normal_system`): everything the forward
    path computes before the eigensolve."""
    return mass_normal_system(design(x)[0], LAYOUT, n_terms=n_terms)


def standard_form_one(x, n_terms: int):
    """The N×N symmetric matrix the forward path diagonalises (K̃), for the bound."""
    return matrices_one(x, n_terms)[0]


def _reduced_state_matrix(x, n_terms, n_modes, n_static):
    beam, g = design(x)
    return reduced_state_matrix_of_modes(*modal_inputs(beam, LAYOUT, n_terms=n_terms), g, n_modes, n_static)[0]


#: batches larger than this are evaluated in chunks of this size inside the compiled function
#: (``lax.map(..., batch_size=CHUNK)``: a vmapped body looped over chunks), so intermediates stay in cache;
#: applied alike to the forward path, the gradient and the bound. Measured at batch 8192: 10–15 % faster
#: forward than one 8192-wide vmap, and no change for the bound (its LAPACK loop is per matrix anyway).
CHUNK = 1024


def batched(f):
    """jit of f mapped over the leading axis: one ``vmap`` up to :data:`CHUNK` rows, chunks of CHUNK above."""

    def run(*args):
        B = jax.tree.leaves(args)[0].shape[0]
        if B <= CHUNK:
            return jax.vmap(f)(*args)
        return jax.lax.map(lambda a: f(*a), args, batch_size=CHUNK)

    return jax.jit(run)


@cache
def make_functions(n_terms: int, n_modes: int, n_static: int) -> dict:
    """The jitted, batched functions (compiled on first call, per batch size), keyed by name."""
    return {
        "forward": batched(lambda x: forward_one(x, n_terms, n_modes, n_static)),
        "grad": batched(jax.value_and_grad(lambda x: objective_one(x, n_terms, n_modes, n_static))),
        "full": batched(lambda x: full_one(x, n_terms)),
        "standard_form": batched(lambda x: standard_form_one(x, n_terms)),
        # the bound: the symmetric eigensolve alone, on precomputed standard-form matrices
        "bound": batched(lambda A: jnp.linalg.eigh(A, symmetrize_input=False)),
        # for the profile: pieces of the forward path
        "matrices": batched(lambda x: matrices_one(x, n_terms)),
        "undamped": batched(lambda x: modal_inputs(design(x)[0], LAYOUT, n_terms=n_terms)),
        "state_matrix": batched(lambda x: _reduced_state_matrix(x, n_terms, n_modes, n_static)),
        "small_eigvals": batched(jnp.linalg.eigvals),
        # the tailoring family (ten variables, one laminate per wall): forward, value + gradient, full
        "tailor_forward": batched(lambda x: forward_one(x, n_terms, n_modes, n_static, tailoring_design)),
        "tailor_grad": batched(jax.value_and_grad(lambda x: objective_one(x, n_terms, n_modes, n_static,
                                                                          tailoring_design))),
        "tailor_full": batched(lambda x: full_one(x, n_terms, tailoring_design)),
    }
