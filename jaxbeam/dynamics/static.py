r"""Static response of the clamped-free beam to tip loads, and its tip flexibility.

A tip load P = (F_x, F_y, F_z, M_z, M_x, M_y) does the virtual work

.. math::

    \delta W = F_x\,\delta u_0(L) + F_y\,\delta v_0(L) + F_z\,\delta w_0(L) + M_z\,\delta\phi(L)
             + M_x\,\delta\theta_x(L) + M_y\,\delta\theta_y(L) = P^T E\,\delta q,

where E (6×N) evaluates the model's generalized tip displacements d = (u0, v0, w0, φ, θx, θy)(L) = E q from
its Galerkin coordinates (the velocity operator T of :mod:`jaxbeam.structure.galerkin` at ξ = 1: for the unshearable
model θx = −v_P', θy = −u_P'). Then K q = Eᵀ P (eq 3.37's K, Hamilton's principle without inertia) and

.. math::

    d = E K^{-1} E^T P = C_{tip} P,

with the symmetric positive semi-definite tip flexibility C_tip (m/N, rad/(N m), …). Units: forces in N,
moments in N m, displacements in m, rotations in rad. M_x and M_y are the moments conjugate to the section
rotations θx and θy of docs/theory.md §1 (their sign follows the rotations' definition, not a right-hand rule
about x and y). Components a model does not have (w0, φ in the bending models; u0, v0, θ in
extension–twist) give zero rows of E: a load on them is rejected.

**Right-handed moments.** The axial displacement is w = w0 + x θy + y θx − F_w φ', and u = u0 − yφ, v = v0 + xφ:
θx is the right-handed rotation about x and φ the right-handed rotation about z, but θy is *minus* the
right-handed rotation about y (a right-handed rotation β about y moves a fibre at x by w = −x β). So for moments
M_x, M_y, M_z given right-handed about the beam axes x, y, z (as the command line takes them)
the conjugate loads are mx = +M_x, my = −M_y, mz = +M_z: :meth:`TipLoad.from_right_handed` does the conversion.

**Along the span.** :func:`static_span` (or :meth:`StaticResponse.span`) evaluates the six displacement fields
(u0, v0, w0, φ, θx, θy)(z) = T(z) q with the model's velocity operator T at any stations z ∈ [0, L], in m
and rad; a field the model lacks is absent (zeros in the arrays, ``None`` in :meth:`StaticSpan.as_dict`).
:func:`tip_twist` is φ(L) alone, a scalar for an optimizer (jit- and grad-able).

Checks (tests/test_structure.py, tests/test_static_response.py): an uncoupled shearable cantilever gives
v(L) = F_y L³/(3 a33) + F_y L/a55 exactly for n_terms ≥ 3 (the basis spans the cubic), and C_tip is symmetric
(Maxwell–Betti); tip values and span fields of coupled boxes (CUS extension–twist, CAS bending–twist, both section
theories) match the exact solution of the uniform beam with restrained warping to ≤ 3e-10 at n_terms = 8 where
kL = 4 (k² = GJ/EΓ). The warping boundary layer e^{−kz} converges slowly in a slender beam: the Table 3.1 box
(kL ≈ 75 at θ = 30°) under a tip torque is 1.2e-3 off in φ(L) at n_terms = 10, 8e-5 at 14, 3e-7 at 20, 1e-12 at 30.
"""

from __future__ import annotations

from functools import cache

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam._pytree import pytree_dataclass, static_field
from jaxbeam._validation import concrete, require_finite
from jaxbeam.structure.galerkin import CB, CTS, FB, FTS, PHI, TX, TY, U0, V0, W0, E, T, basis_values, get_model

#: generalized tip displacements, in the order of :class:`TipLoad`'s conjugate loads
TIP_COMPONENTS = ("u0", "v0", "w0", "phi", "theta_x", "theta_y")
_INDEX = (U0, V0, W0, PHI, TX, TY)


#: units of the tip displacements and of the span fields (SI)
UNITS = {"z": "m", "u0": "m", "v0": "m", "w0": "m", "phi": "rad", "theta_x": "rad", "theta_y": "rad"}
#: load names of :class:`TipLoad`, conjugate to :data:`TIP_COMPONENTS` in that order
LOAD_NAMES = ("fx", "fy", "fz", "mz", "mx", "my")


@pytree_dataclass
class TipLoad:
    """Static tip loads: forces ``fx``, ``fy``, ``fz`` (N) along x (chord), y (flap), z (span); torque ``mz``
    (N m, conjugate to φ: right-handed about z) and moments ``mx``, ``my`` (N m, conjugate to θx, θy: ``mx`` is
    right-handed about x, ``my`` is *minus* the right-handed moment about y, since θy is minus the right-handed
    rotation about y). Build one from right-handed moments with :meth:`from_right_handed`."""

    fx: jax.Array = 0.0
    fy: jax.Array = 0.0
    fz: jax.Array = 0.0
    mz: jax.Array = 0.0
    mx: jax.Array = 0.0
    my: jax.Array = 0.0

    def __check_init__(self):
        for name in ("fx", "fy", "fz", "mz", "mx", "my"):
            require_finite(f"tip load {name}", getattr(self, name))

    def vector(self) -> jax.Array:
        """P = (F_x, F_y, F_z, M_z, M_x, M_y), conjugate to :data:`TIP_COMPONENTS`."""
        return jnp.stack([jnp.asarray(v, jnp.float64) for v in (self.fx, self.fy, self.fz, self.mz, self.mx, self.my)])

    @classmethod
    def from_right_handed(cls, fx=0.0, fy=0.0, fz=0.0, mx=0.0, my=0.0, mz=0.0) -> TipLoad:
        """The tip load of forces (F_x, F_y, F_z) in N along x (chord), y (flap), z (span) and moments
        (M_x, M_y, M_z) in N m **right-handed** about the beam axes x, y, z: ``mx = M_x``, ``my = −M_y`` (the
        load conjugate to θy, which is minus the right-handed rotation about y), ``mz = M_z``."""
        return cls(fx=fx, fy=fy, fz=fz, mz=mz, mx=mx, my=-my)

    def right_handed(self) -> dict[str, float]:
        """The concrete load as forces and right-handed moments, ``{"fx", "fy", "fz", "mx", "my", "mz"}``
        (N, N m): the inverse of :meth:`from_right_handed`."""
        v = {k: float(np.asarray(getattr(self, k))) for k in LOAD_NAMES}
        return {"fx": v["fx"], "fy": v["fy"], "fz": v["fz"], "mx": v["mx"], "my": -v["my"] + 0.0, "mz": v["mz"]}


@cache
def _tip_rows(model: str, n_terms: int) -> tuple[np.ndarray, tuple[int, ...]]:
    """(E at L = 1 split by derivative order p: array (6, N) per p; the p of each row)."""
    spec = get_model(model)
    order = dict(spec.fields)
    offset = {name: k * n_terms for k, (name, _) in enumerate(spec.fields)}
    N = len(spec.fields) * n_terms
    rows = np.zeros((6, N))
    powers = [0] * 6
    for r, target in enumerate(_INDEX):
        for idx, field, p, coef in spec.velocities:
            if idx == target:
                rows[r, offset[field] : offset[field] + n_terms] += coef * basis_values(n_terms, order[field], 1.0, p)[:, 0]
                powers[r] = p
    return rows, tuple(powers)


def tip_operator(model: str, n_terms: int, length) -> jax.Array:
    """E (6×N): d = (u0, v0, w0, φ, θx, θy)(L) = E q; zero rows for components the model lacks."""
    rows, powers = _tip_rows(get_model(model).name, n_terms)
    L = jnp.asarray(length, jnp.float64)
    scale = jnp.stack([L ** (-p) for p in powers])
    return jnp.asarray(rows) * scale[:, None]


def present_components(model: str) -> tuple[str, ...]:
    """The generalized tip displacements a model has."""
    rows, _ = _tip_rows(get_model(model).name, 1)
    return tuple(c for c, r in zip(TIP_COMPONENTS, rows) if np.any(r))


@pytree_dataclass
class StaticSpan:
    """The static solution along the span (:func:`static_span`).

    Attributes:
        z: stations, m, shape (n,).
        values: (u0, v0, w0, φ, θx, θy)(z) in m and rad, shape (6, n), rows in :data:`TIP_COMPONENTS` order;
            zero rows for the fields the model lacks.
        present: the fields the model has (static).
    """

    z: jax.Array
    values: jax.Array
    present: tuple[str, ...] = static_field(default=TIP_COMPONENTS)

    def __getitem__(self, name: str) -> jax.Array | None:
        """One field along the span (m or rad), ``None`` when the model lacks it."""
        if name not in TIP_COMPONENTS:
            raise KeyError(f"{name!r} is not one of {list(TIP_COMPONENTS)}")
        return self.values[TIP_COMPONENTS.index(name)] if name in self.present else None

    def as_dict(self) -> dict[str, list[float] | None]:
        """``{"z": [...], "u0": [...] or None, ...}`` (m, rad; concrete values), for JSON."""
        vals = np.asarray(self.values)
        out: dict[str, list[float] | None] = {"z": np.asarray(self.z).tolist()}
        for k, c in enumerate(TIP_COMPONENTS):
            out[c] = vals[k].tolist() if c in self.present else None
        return out


@pytree_dataclass
class StaticResponse:
    """Result of :func:`static_response`.

    Attributes:
        q: Galerkin coordinates of the deflected beam (N,).
        tip: generalized tip displacements (u0, v0, w0, φ, θx, θy)(L), m and rad, (6,).
        flexibility: tip flexibility C_tip = E K⁻¹ Eᵀ (6×6), SI (m/N, rad/(N m), m/(N m) …).
        length: span L, m (for :meth:`span`).
        discretisation: the structure's :class:`~jaxbeam.structure.discretisation.Discretisation` (static).
    """

    q: jax.Array
    tip: jax.Array
    flexibility: jax.Array
    length: jax.Array = None
    discretisation: object = static_field(default=None)

    @property
    def present(self) -> tuple[str, ...]:
        """The tip displacements the model has (the others are zero)."""
        return present_components(self.discretisation.model)

    def tip_dict(self, absent=0.0) -> dict[str, float]:
        """``{"u0": …, …, "theta_y": …}`` (m, rad); a component the model lacks is ``absent`` (default 0.0, e.g.
        ``None`` for JSON) — every component is reported when the discretisation is unknown."""
        have = TIP_COMPONENTS if self.discretisation is None else self.present
        return {c: (v if c in have else absent) for c, v in zip(TIP_COMPONENTS, np.asarray(self.tip).tolist())}

    def span(self, z=None, *, n_points: int = 21) -> StaticSpan:
        """The solution along the span (:func:`static_span`) at stations ``z`` (m), default ``n_points``
        equally spaced from root to tip."""
        if self.discretisation is None or self.length is None:
            raise ValueError("this StaticResponse has no discretisation/length; use static_span(structure, q, z)")
        return _span(self.discretisation.model, self.discretisation.n_terms, self.length, self.q, z, n_points)


def static_response(structure, load: TipLoad) -> StaticResponse:
    """Static deflection of an assembled :class:`~jaxbeam.structure.assembled.Structure` under tip loads (traceable;
    differentiable in every leaf of the structure and the load). Moments are conjugate to jaxbeam's rotations
    (:class:`TipLoad`; right-handed ones through :meth:`TipLoad.from_right_handed`)."""
    d = structure.discretisation
    P = load.vector()
    p = concrete(P)
    if p is not None:
        require_finite("tip load", p)
        have = present_components(d.model)
        bad = [f"{name}" for name, c, v in zip(LOAD_NAMES, TIP_COMPONENTS, p) if v != 0 and c not in have]
        if bad:
            raise ValueError(f"tip load component(s) {bad} act on displacements the {d.model!r} model lacks "
                             f"(it has {list(have)}); use model = 'full'")
    return _static(structure, P)


@jax.jit
def _static(structure, P):
    d = structure.discretisation
    E = tip_operator(d.model, d.n_terms, structure.length)
    Lk = jnp.linalg.cholesky(structure.K)
    solve = lambda B: jax.scipy.linalg.cho_solve((Lk, True), B)  # noqa: E731
    KinvEt = solve(E.T)
    C = E @ KinvEt
    C = 0.5 * (C + C.T)
    q = KinvEt @ P
    return StaticResponse(q=q, tip=E @ q, flexibility=C, length=jnp.asarray(structure.length, jnp.float64),
                          discretisation=d)


def tip_twist(structure, load: TipLoad) -> jax.Array:
    """φ(L), rad: the tip twist (right-handed about z) under ``load`` — a scalar objective for an optimizer
    (jit-, vmap- and grad-able in every leaf of the structure and the load). The model must have φ
    (``"full"`` or ``"extension-twist"``)."""
    if "phi" not in present_components(structure.discretisation.model):
        raise ValueError(f"model {structure.discretisation.model!r} has no twist φ; use model = 'full'")
    return static_response(structure, load).tip[3]


# --- along the span ------------------------------------------------------------------------------------


def _legendre_basis(n: int, order: int, x):
    """N_k(ξ) = ξ^r P_{k−1}(2ξ − 1), k = 1 … n, at a scalar ξ (traceable; three-term recurrence)."""
    t = 2.0 * x - 1.0
    P = [jnp.ones_like(t), t]
    for k in range(1, n - 1):
        P.append(((2 * k + 1) * t * P[k] - k * P[k - 1]) / (k + 1))
    return x**order * jnp.stack(P[:n])


def _basis_traced(n: int, order: int, xi, p: int):
    """:func:`~jaxbeam.structure.galerkin.basis_values` for traced ξ (shape (n, len(ξ)), p-th ξ-derivative)."""
    f = lambda x: _legendre_basis(n, order, x)  # noqa: E731
    for _ in range(p):
        f = jax.jacfwd(f)
    return jax.vmap(f)(jnp.atleast_1d(xi)).T


def _span_operator(model: str, n_terms: int, xi, length):
    """T(ξ) (6, n_points, N): the fields (u0, v0, w0, φ, θx, θy) at ξ from q. Concrete ξ: the numpy basis (no
    tracing, no eager kernels), scaled by L^{−p}; traced ξ: the traceable recurrence."""
    spec = get_model(model)
    order = dict(spec.fields)
    offset = {name: k * n_terms for k, (name, _) in enumerate(spec.fields)}
    N = len(spec.fields) * n_terms
    xic = concrete(xi)
    L = jnp.asarray(length, jnp.float64)
    if xic is not None:
        xic = np.atleast_1d(xic)
        powers = sorted({p for *_, p, _ in spec.velocities})
        R = {p: np.zeros((6, xic.size, N)) for p in powers}
        for r, target in enumerate(_INDEX):
            for idx, field, p, coef in spec.velocities:
                if idx == target:
                    R[p][r, :, offset[field] : offset[field] + n_terms] += coef * basis_values(n_terms, order[field], xic, p).T
        return sum(jnp.asarray(R[p]) * L ** (-p) for p in powers)
    xi = jnp.atleast_1d(xi)
    rows = []
    for target in _INDEX:
        row = jnp.zeros((xi.shape[0], N))
        for idx, field, p, coef in spec.velocities:
            if idx == target:
                block = coef * _basis_traced(n_terms, order[field], xi, p).T * L ** (-p)
                row = row.at[:, offset[field] : offset[field] + n_terms].add(block)
        rows.append(row)
    return jnp.stack(rows)


def _span(model: str, n_terms: int, length, q, z, n_points: int) -> StaticSpan:
    L = jnp.asarray(length, jnp.float64)
    if z is None:
        if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or n_points < 2:
            raise ValueError(f"n_points={n_points!r} must be an integer >= 2")
        xi = np.linspace(0.0, 1.0, int(n_points))
        z = jnp.asarray(xi) * L
    else:
        z = jnp.atleast_1d(jnp.asarray(z, jnp.float64))
        zc, Lc = concrete(z), concrete(L)
        if zc is not None:
            require_finite("span stations z", zc)
            if Lc is not None and (np.any(zc < 0) or np.any(zc > Lc * (1 + 1e-12))):
                raise ValueError(f"span stations z must lie in [0, L = {float(Lc):g} m], got {zc.min():g} … {zc.max():g}")
        xi = z / L if (zc is None or Lc is None) else np.clip(zc / Lc, 0.0, 1.0)
    Tz = _span_operator(model, n_terms, xi, L)
    return StaticSpan(z=z, values=Tz @ jnp.asarray(q), present=present_components(model))


def static_span(structure, solution, z=None, *, n_points: int = 21) -> StaticSpan:
    """The static solution along the span: (u0, v0, w0, φ, θx, θy)(z), m and rad (:class:`StaticSpan`).

    Args:
        structure: the assembled :class:`~jaxbeam.structure.assembled.Structure` the solution belongs to.
        solution: a :class:`StaticResponse` of it, or its Galerkin coordinates q (N,).
        z: stations, m, in [0, L] (a scalar or a 1-D array; may be traced); default ``n_points`` equally spaced
            stations from the root to the tip.

    Fields the model lacks are zero rows (``None`` in :meth:`StaticSpan.as_dict`). Differentiable in q, the
    structure's leaves and z (traced stations use a traceable Legendre recurrence, concrete ones the basis of
    :func:`~jaxbeam.structure.galerkin.basis_values`).
    """
    d = structure.discretisation
    q = solution.q if isinstance(solution, StaticResponse) else solution
    N = len(get_model(d.model).fields) * d.n_terms
    if jnp.shape(q) != (N,):
        raise ValueError(f"q has shape {jnp.shape(q)}; the {d.model!r} model at n_terms = {d.n_terms} has {N} coordinates")
    return _span(d.model, d.n_terms, structure.length, q, z, n_points)


# --- the model a static tip-load analysis needs ----------------------------------------------------------

#: strains whose coupling with the twist rate T makes a load twist the beam (bending–twist, shear–twist,
#: extension–twist)
_TWIST_PARTNERS = (E, CB, FB, CTS, FTS)
_STRAIN_LABEL = {E: "extension", CB: "chord bending", FB: "flap bending", CTS: "chordwise shear",
                 FTS: "flapwise shear"}


def twist_couplings(a, rtol: float = 1e-6) -> list[str]:
    """Section couplings with the twist rate, ``["a17", "a37", …]``: a_iT between T and the extension, bending
    or transverse shear strains with |a_iT| > rtol·√(a_ii a_TT) (``a``: the concrete 7×7 section stiffness).
    Any of them makes bending or extension loads twist the beam, which only the ``"full"`` model shows."""
    a = np.asarray(a, np.float64)
    out = []
    for i in _TWIST_PARTNERS:
        scale = np.sqrt(abs(a[i, i] * a[T, T]))
        if scale > 0 and abs(a[i, T]) > rtol * scale:
            out.append(f"a{i + 1}{T + 1}")
    return out


def static_model(model: str, a, load: TipLoad) -> tuple[str, str | None]:
    """The Galerkin model a static tip-load analysis takes by default, and why it differs from ``model``.

    ``model`` (e.g. a design's ``[analysis]`` model) is kept unless the section couples twist with extension,
    bending or shear (:func:`twist_couplings`), or the load has an axial force F_z or a torque M_z, or a load
    component ``model`` lacks: then ``"full"`` (every field, every coupling), so that the twist is present.

    Returns:
        ``(model, reason)``: ``reason`` is ``None`` when ``model`` is kept, else a sentence for the user.
    """
    get_model(model)
    p = concrete(load.vector())
    reasons = []
    if model != "full":
        if p is not None and (p[2] != 0 or p[3] != 0):
            reasons.append("the load has an axial force F_z or a torque M_z")
        coupled = twist_couplings(a)
        if coupled:
            labels = ", ".join(_STRAIN_LABEL[int(c[1]) - 1] for c in coupled)
            reasons.append(f"the section couples twist with {labels} ({', '.join(coupled)})")
        if p is not None and not reasons:
            have = present_components(model)
            lacking = [n for n, c, v in zip(LOAD_NAMES, TIP_COMPONENTS, p) if v != 0 and c not in have]
            if lacking:
                reasons.append(f"the {model!r} model lacks the loaded component(s) {lacking}")
    if not reasons:
        return model, None
    return "full", f"model 'full' instead of {model!r}: " + "; ".join(reasons)


__all__ = ["TipLoad", "StaticResponse", "StaticSpan", "static_response", "static_span", "tip_twist", "tip_operator",
           "TIP_COMPONENTS", "LOAD_NAMES", "UNITS", "present_components", "twist_couplings", "static_model"]
