r"""Piezoelectric layers as wall plies; boundary-moment sensor/actuator channels → C11, C22, K_c.

Thesis chapter 4 (eqs 4.1–4.3, 4.21–4.36) with docs/theory.md §5's corrections.

**Materials.** A thin piezoceramic layer poled through its thickness (along n), in plane stress
(σ_nn = 0), has the reduced constants (docs/theory.md §5)

.. math::

    \bar e_{31} = e_{31} - \frac{c_{13} e_{33}}{c_{33}},\qquad
    \bar\varepsilon_{33} = \varepsilon^S_{33} + \frac{e_{33}^2}{c_{33}},\qquad
    Q_{11} = Q_{22} = c_{11} - \frac{c_{13}^2}{c_{33}}

(PZT-4: ē31 = −14.96 C/m², ε̄33 = 7.60e-9 F/m, Q11 = 91.0 GPa). Its elastic part is an ordinary
:class:`~jaxbeam.structure.materials.Orthotropic` ply whose engineering constants reproduce the full stiffness c_ij,
so the layer enters A, B, D, K_ij and the mass terms m0, m1, m2 like any ply (docs/theory.md §5: the layers
change M and K even at zero gain).

**Channels.** Each layer spans the whole length and acts as a collocated sensor and actuator of one
channel: ``"flap"`` (electrode polarity σ_x(s) = sign(y), moment about x, tip rotation θx) or ``"chord"``
(σ_y(s) = sign(x), moment about y, θy). Under a field E₃ the layer's induced resultants are
N^p = ē31 E₃ (n₊ − n₋), M^p = ē31 E₃ (n₊² − n₋²)/2 in both the hoop and span directions. With the
hoop-stress-free condition N_ss = 0 (eq 2.34) the induced tip moment is (eq 4.1, 4.3)

.. math::

    \tilde M_x = E_3\, C_{M_x},\qquad
    C_{M_x} = \oint \sigma_x(s)\,\bar e_{31}\Big[(n_+ - n_-)\Big(y\big(1 - \tfrac{A_{12}}{A_{11}}\big)
      + \tfrac{dx}{ds}\tfrac{B_{12}}{A_{11}}\Big) - \tfrac{dx}{ds}\tfrac{n_+^2 - n_-^2}{2}\Big]\,ds

(N m per V/m; A12/A11 is the hoop-coupling factor of the whole wall laminate at s), and eq 4.2 with
x, dy/ds for C_My. The sensor charge is q = ∫ D₃ dA with D₃ = ē31 ε_zz at the layer's mid-surface
(eqs 4.23–4.24); since ∫₀ᴸ θ' dz = θ(L), the sensor voltage over the electrode capacitance
C_p = ε̄33 L ∮_cov ds / h_p is V_S = C^S θ(L) (eqs 4.25–4.26),

.. math::

    C^S_x = \frac{\oint \sigma_x\,\bar e_{31}\,[\,y\,\chi - \tfrac{dx}{ds}(n_m - \chi' )\,]\,ds}
                 {\bar\varepsilon_{33}\, L \oint_{\mathrm{cov}} ds},

with χ = 1, χ' = 0 (eq 4.23 as printed: only the span strain) or, with ``sensor_hoop=True``, the hoop strain
of the N_ss = 0 condition included (χ = 1 − A12/A11, χ' = B12/A11: the sensor kernel then equals the
actuator's, the reciprocal collocated pair). The feedback E₃ = k V_S / h_a gives the tip moment
M̃x = −k C11 θx(L) with (eqs 4.28–4.29)

.. math::

    C_{11} = \frac{C_{M_x} C^S_x}{h_a},\qquad C_{22} = \frac{C_{M_y} C^S_y}{h_a}\qquad [\mathrm{N\,m/rad}],

which for one layer covering the contour with no hoop coupling reduces to
C11 = ē31² h_p (∮|y| ds)² / (ε̄33 L ∮ds) (docs/theory.md §5). The control matrix (eq 4.36, lost from the
thesis text) is

.. math::

    \mathbf K_C = C_{11} F_x F_x^T + C_{22} F_y F_y^T,\qquad F_x = N_{\theta_x}(L),\ F_y = N_{\theta_y}(L),

so K_p K_C is a tip rotational spring and K_v K_C a tip rotational damper (eq 4.35).

Contour integrals of the channel coefficients are exact: on each straight wall the integrand is
sign(linear)·linear, integrated piecewise with the sign change located exactly.
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam._pytree import pytree_dataclass, static_field
from jaxbeam._validation import array_module, concrete, require_finite, require_positive
from jaxbeam.structure.beam import Beam
from jaxbeam.structure.galerkin import TX, TY, basis_values, get_model
from jaxbeam.structure.laminate import Laminate, ply_interfaces
from jaxbeam.structure.materials import Orthotropic, as_leaf, check_admissible, orthotropic
from jaxbeam.structure.section import (
    MAX_WALL_THICKNESS_TO_LENGTH,
    SectionProperties,
    section_properties,
    wall_stiffness,
)

#: channel names, in the order of every per-channel array (gains, C11/C22, columns of F)
CHANNELS = ("flap", "chord")
#: the channel of a layer whose per-wall electrodes serve both channels (:class:`PiezoLayer`)
BOTH = "both"
#: the total piezo thickness on a wall may not exceed this multiple of the host wall's thickness
MAX_PIEZO_TO_HOST_THICKNESS = 1.0


# --- materials -----------------------------------------------------------------------------------------


@pytree_dataclass
class PiezoMaterial:
    """A piezoceramic poled through the thickness, as a thin layer (SI).

    Attributes:
        elastic: the layer's elastic constants as an orthotropic ply (axes 1, 2 in plane, 3 = poling).
        e31: reduced piezoelectric constant ē31, C/m² (N/(V m)).
        eps33: reduced permittivity ε̄33, F/m.
    """

    elastic: Orthotropic
    e31: jax.Array
    eps33: jax.Array


def transversely_isotropic_stiffness(c11, c12, c13, c33, c44) -> np.ndarray:
    """6×6 stiffness (Voigt 11, 22, 33, 23, 13, 12) of a hexagonal (6mm) crystal poled along 3, Pa."""
    c66 = 0.5 * (c11 - c12)
    C = np.zeros((6, 6))
    C[:3, :3] = [[c11, c12, c13], [c12, c11, c13], [c13, c13, c33]]
    C[3, 3] = C[4, 4] = c44
    C[5, 5] = c66
    return C


def piezo_material(*, c11, c12, c13, c33, c44, e31, e33, eps33S, rho) -> PiezoMaterial:
    """A poled piezoceramic from its full constants: stiffness c_ij at constant field (Pa), stress
    constants e31, e33 (C/m²), clamped permittivity ε33^S (F/m), density (kg/m³).

    The reduced ē31 = e31 − c13 e33/c33 and ε̄33 = ε33^S + e33²/c33 (docs/theory.md §5); the engineering
    constants come from inverting the stiffness, so Q11 = c11 − c13²/c33 as for any ply.
    """
    vals = dict(c11=c11, c12=c12, c13=c13, c33=c33, c44=c44, e31=e31, e33=e33, eps33S=eps33S, rho=rho)
    for k, v in vals.items():
        require_finite(k, v)
    for k in ("c11", "c33", "c44", "eps33S", "rho"):
        require_positive(k, vals[k])
    S = np.linalg.inv(transversely_isotropic_stiffness(c11, c12, c13, c33, c44))
    el = orthotropic(
        E1=1 / S[0, 0], E2=1 / S[1, 1], E3=1 / S[2, 2],
        G12=1 / S[5, 5], G13=1 / S[4, 4], G23=1 / S[3, 3],
        nu12=-S[0, 1] / S[0, 0], nu13=-S[0, 2] / S[0, 0], nu23=-S[1, 2] / S[1, 1], rho=rho,
    )
    return PiezoMaterial(
        elastic=el,
        e31=as_leaf(e31 - c13 * e33 / c33),
        eps33=as_leaf(eps33S + e33**2 / c33),
    )


def piezo_material_reduced(*, elastic: Orthotropic, e31_bar, eps33_bar) -> PiezoMaterial:
    """A piezo layer material given directly by its reduced constants ē31 (C/m²), ε̄33 (F/m)."""
    require_finite("e31_bar", e31_bar)
    require_positive("eps33_bar", eps33_bar, "F/m")
    check_admissible(elastic)
    return PiezoMaterial(
        elastic=elastic, e31=as_leaf(e31_bar), eps33=as_leaf(eps33_bar)
    )


#: PZT-4, thesis Table 4.8 (c11 = c22 = 139, c12 = 77.77, c13 = 74.30, c33 = 115, c44 = 25.59 GPa,
#: ρ = 7498 kg/m³, e31 = −5.202, e33 = 15.101 C/m²) plus ε33^S = 5.62e-9 F/m (not in the thesis; docs/theory.md §5).
PZT4 = piezo_material(
    c11=139e9, c12=77.77e9, c13=74.30e9, c33=115e9, c44=25.59e9,
    e31=-5.202, e33=15.101, eps33S=5.62e-9, rho=7498.0,
)

#: PZT-5H, thesis Table 4.1 with docs/theory.md §6's corrections: E = 63 GPa (not 6.3), ν = 0.28, G = 24.8 GPa,
#: ρ = 7600 kg/m³, d31 = −166e-12 m/V, ε̄ = 1.593e-8 F/m; ē31 = d31 Q11 = −11.35 C/m²
#: (Q11 = E/(1 − ν²) = 68.36 GPa).
_PZT5H_E, _PZT5H_NU = 63e9, 0.28
PZT5H = piezo_material_reduced(
    elastic=orthotropic(
        E1=_PZT5H_E, E2=_PZT5H_E, E3=_PZT5H_E, G12=24.8e9, G13=24.8e9, G23=24.8e9,
        nu12=_PZT5H_NU, nu13=_PZT5H_NU, nu23=_PZT5H_NU, rho=7600.0,
    ),
    e31_bar=-166e-12 * _PZT5H_E / (1 - _PZT5H_NU**2),
    eps33_bar=1.593e-8,
)

PIEZO_MATERIALS: dict[str, PiezoMaterial] = {"PZT-4": PZT4, "PZT-5H": PZT5H}


def get_piezo_material(name: str) -> PiezoMaterial:
    """A built-in piezo material by name (see :data:`PIEZO_MATERIALS`)."""
    try:
        return PIEZO_MATERIALS[name]
    except KeyError:
        raise ValueError(f"unknown piezo material {name!r}; built-in: {sorted(PIEZO_MATERIALS)}") from None


# --- layers and layouts --------------------------------------------------------------------------------


@pytree_dataclass
class PiezoLayer:
    """One full-span piezo layer: a ply added to the covered walls, sensor and actuator of one channel.

    Attributes:
        material: :class:`PiezoMaterial`.
        thickness: layer thickness h_p = n₊ − n₋, m (array leaf: differentiable).
        channel: ``"flap"`` (σ = sign(y), tip rotation θx), ``"chord"`` (σ = sign(x), θy) or ``"both"``: one
            ply whose electrode on each covered wall serves both channels (the wall's field is the
            superposition σ_x V_flap + σ_y V_chord, and its charge is read by both), so each channel's C is
            that of the whole ply — for the same PZT thickness twice the C of two stacked layers of half the
            thickness (docs/theory.md §5.2). Every covered wall must then have one sign of x and one of y
            about the pole (the diamond's walls do; a box flange straddling x = 0 would need split electrodes).
            Static.
        position: where the ply goes in each covered wall's stack: ``"outer"`` (after every host ply and
            every earlier outer layer), ``"inner"`` (before every host ply and earlier inner layer), or an
            integer k (inserted before host ply k, 0 … n_plies). Static.
        walls: indices of the covered walls (wall i runs from vertex i to i + 1), or ``None`` for all.
            Static.
    """

    material: PiezoMaterial
    thickness: jax.Array
    channel: str = static_field()
    position: str | int = static_field(default="outer")
    walls: tuple[int, ...] | None = static_field(default=None)

    def __check_init__(self):
        check_layer(self)


@pytree_dataclass
class PiezoLayout:
    """The piezo layers of an adaptive beam, at most one per channel.

    Attributes:
        layers: tuple of :class:`PiezoLayer`.
        sensor_hoop: include the hoop strain of the N_ss = 0 condition in the sensor charge (static;
            default ``False``: D₃ = ē31 ε_zz as eq 4.23 prints it).
    """

    layers: tuple[PiezoLayer, ...]
    sensor_hoop: bool = static_field(default=False)


    def __check_init__(self):
        check_layout(self)

    def layer(self, channel: str) -> PiezoLayer | None:
        """The layer serving ``channel`` (its own, or a ``"both"`` layer), or None."""
        for lay in self.layers:
            if lay.channel in (channel, BOTH):
                return lay
        return None

    @property
    def channels(self) -> tuple[str, ...]:
        """The channels present, in :data:`CHANNELS` order."""
        return tuple(c for c in CHANNELS if self.layer(c) is not None)

    def with_thickness(self, thickness) -> PiezoLayout:
        """Every layer's thickness set to ``thickness`` (m; may be traced)."""
        return self.replace(layers=tuple(lay.replace(thickness=jnp.asarray(thickness)) for lay in self.layers))


def piezo_layer(
    channel: str,
    thickness,
    material: PiezoMaterial | str = "PZT-4",
    position: str | int = "outer",
    walls: Sequence[int] | None = None,
) -> PiezoLayer:
    """Build and validate a :class:`PiezoLayer` (thickness in m)."""
    mat = get_piezo_material(material) if isinstance(material, str) else material
    walls_t = None if walls is None else tuple(int(w) for w in walls)
    lay = PiezoLayer(
        material=mat, thickness=jnp.asarray(thickness, jnp.float64), channel=channel, position=position,
        walls=walls_t,
    )
    check_layer(lay)
    return lay


def piezo_layout(layers: Sequence[PiezoLayer], *, sensor_hoop: bool = False) -> PiezoLayout:
    """Build and validate a :class:`PiezoLayout`."""
    lay = PiezoLayout(layers=tuple(layers), sensor_hoop=bool(sensor_hoop))
    check_layout(lay)
    return lay


def check_layer(lay: PiezoLayer, n_walls: int | None = None, n_host_plies: int | None = None) -> None:
    """Raise ``ValueError`` for an unknown channel or position, a non-positive thickness, a bad wall
    index or inadmissible constants (tracers are skipped)."""
    if lay.channel not in (*CHANNELS, BOTH):
        raise ValueError(f"unknown piezo channel {lay.channel!r}; choose one of {[*CHANNELS, BOTH]}")
    pos = lay.position
    if isinstance(pos, bool) or not (pos in ("outer", "inner") or isinstance(pos, (int, np.integer))):
        raise ValueError(f"piezo layer position={pos!r} must be 'outer', 'inner' or a ply index")
    if isinstance(pos, (int, np.integer)) and (pos < 0 or (n_host_plies is not None and pos > n_host_plies)):
        bound = "" if n_host_plies is None else f" ... {n_host_plies}"
        raise ValueError(f"piezo layer position={pos!r} must be a host ply index 0{bound}")
    t = concrete(lay.thickness)
    if t is not None:
        if t.shape != ():
            raise ValueError(f"piezo layer thickness must be a scalar, got shape {t.shape}")
        require_positive(f"piezo {lay.channel} layer thickness", t, "m")
    if lay.walls is not None:
        if len(lay.walls) == 0:
            raise ValueError(f"piezo {lay.channel} layer covers no wall (walls={list(lay.walls)})")
        if len(set(lay.walls)) != len(lay.walls):
            raise ValueError(f"piezo {lay.channel} layer walls={list(lay.walls)} has repeated indices")
        for w in lay.walls:
            if w < 0 or (n_walls is not None and w >= n_walls):
                raise ValueError(
                    f"piezo {lay.channel} layer wall index {w} is out of range"
                    + ("" if n_walls is None else f" for a polygon of {n_walls} walls (0 ... {n_walls - 1})")
                )
    e31, eps = concrete(lay.material.e31), concrete(lay.material.eps33)
    if e31 is not None:
        require_finite("e31_bar", e31)
    if eps is not None:
        require_positive("eps33_bar", eps, "F/m")
    check_admissible(lay.material.elastic)


def check_layout(layout: PiezoLayout, beam: Beam | None = None) -> None:
    """Validate a layout, and against ``beam`` (wall indices, thickness limits) when given."""
    if not isinstance(layout, PiezoLayout):
        raise ValueError(f"expected a PiezoLayout, got {type(layout).__name__}")
    if len(layout.layers) == 0:
        raise ValueError("a piezo layout needs at least one layer (channels: 'flap', 'chord')")
    seen = set()
    n_walls = None if beam is None else int(np.shape(beam.points)[0])
    host = None if beam is None else _wall_laminates(beam)
    n_host = None if host is None else min(w.n_plies for w in host)
    for lay in layout.layers:
        check_layer(lay, n_walls, n_host)
        serves = CHANNELS if lay.channel == BOTH else (lay.channel,)
        if seen.intersection(serves):
            raise ValueError(f"piezo channel(s) {sorted(seen.intersection(serves))} have more than one layer; give "
                             f"one per channel (a {BOTH!r} layer serves both)")
        seen.update(serves)
    if beam is None:
        return
    P = concrete(beam.points)
    lengths = None if P is None else np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
    for w in range(n_walls):
        h_host = concrete(host[w].thickness)
        tp = [concrete(lay.thickness) for lay in layout.layers if lay.walls is None or w in lay.walls]
        if h_host is None or any(t is None for t in tp) or not tp:
            continue
        total = float(sum(tp))
        if total > MAX_PIEZO_TO_HOST_THICKNESS * float(h_host):
            raise ValueError(
                f"piezo thickness {total!r} m on wall {w} exceeds the host wall thickness {float(h_host)!r} m "
                f"(limit {MAX_PIEZO_TO_HOST_THICKNESS} x host): the layers are no longer thin plies of the wall"
            )
        if lengths is not None and total + float(h_host) > MAX_WALL_THICKNESS_TO_LENGTH * lengths[w]:
            raise ValueError(
                f"piezo thickness {total!r} m makes wall {w} {total + float(h_host)!r} m thick, more than "
                f"{MAX_WALL_THICKNESS_TO_LENGTH} of its length {lengths[w]!r} m (thin-wall theory)"
            )


# --- the adaptive beam ---------------------------------------------------------------------------------


def _wall_laminates(beam: Beam) -> tuple[Laminate, ...]:
    V = int(np.shape(beam.points)[0])
    return (beam.walls,) * V if isinstance(beam.walls, Laminate) else tuple(beam.walls)


def _covers(lay: PiezoLayer, w: int) -> bool:
    return lay.walls is None or w in lay.walls


def _stack_wall(host: Laminate, layers: Sequence[PiezoLayer]) -> tuple[Laminate, dict[str, int]]:
    """Host plies plus the piezo plies covering this wall; returns the laminate and each channel's ply index."""
    n_host = host.n_plies
    inner = [lay for lay in layers if lay.position == "inner"]
    outer = [lay for lay in layers if lay.position == "outer"]
    at = {k: [lay for lay in layers if not isinstance(lay.position, str) and lay.position == k] for k in range(n_host + 1)}
    # order: inner layers (latest innermost), host ply k preceded by the layers at position k, outer layers
    plies: list[tuple[str, object]] = [("piezo", lay) for lay in reversed(inner)]
    for k in range(n_host + 1):
        plies += [("piezo", lay) for lay in at[k]]
        if k < n_host:
            plies.append(("host", k))
    plies += [("piezo", lay) for lay in outer]
    xp = array_module(host, [lay.thickness for lay in layers])  # numpy for a concrete design: no eager XLA ops
    angles, thick, mats, index = [], [], [], {}
    for i, (kind, item) in enumerate(plies):
        if kind == "host":
            angles.append(xp.asarray(host.angles)[item])
            thick.append(xp.asarray(host.thicknesses)[item])
            mats.append(jax.tree.map(lambda v, k=item: xp.asarray(v)[k], host.material))
        else:
            angles.append(xp.zeros(()))
            thick.append(xp.asarray(item.thickness, np.float64))
            mats.append(item.material.elastic)
            for ch in (CHANNELS if item.channel == BOTH else (item.channel,)):
                index[ch] = i
    stack = lambda vs: jnp.asarray(xp.stack([xp.asarray(x, np.float64) for x in vs]))  # noqa: E731
    lam = Laminate(angles=stack(angles), thicknesses=stack(thick), material=jax.tree.map(lambda *v: stack(v), *mats))
    return lam, index


def adaptive_walls(beam: Beam, layout: PiezoLayout) -> tuple[tuple[Laminate, ...], tuple[dict[str, int], ...]]:
    """Every wall's laminate with its piezo plies, and per wall the ply index of each channel's layer."""
    host = _wall_laminates(beam)
    out, idx = [], []
    for w, lam in enumerate(host):
        lam_w, index = _stack_wall(lam, [lay for lay in layout.layers if _covers(lay, w)])
        out.append(lam_w)
        idx.append(index)
    return tuple(out), tuple(idx)


def adaptive_beam(beam: Beam, layout: PiezoLayout) -> Beam:
    """The host beam with the piezo layers as plies of its walls (the polygon stays the mid-line of the
    combined wall). Walls stay one shared (CUS) laminate when every layer covers every wall."""
    walls, _ = adaptive_walls(beam, layout)
    uniform = isinstance(beam.walls, Laminate) and all(lay.walls is None for lay in layout.layers)
    return beam.replace(walls=walls[0] if uniform else walls)


# --- channel coefficients ------------------------------------------------------------------------------


@pytree_dataclass
class ChannelCoefficients:
    """Per-channel coefficients, arrays of shape (2,) ordered as :data:`CHANNELS` (zero where absent).

    Attributes:
        c: C11 (flap), C22 (chord), N m/rad (eqs 4.28–4.29).
        moment: actuator moment per unit field C_Mx, C_My, N m/(V/m) (eqs 4.1–4.3).
        sensor: sensor voltage per unit tip rotation C^S_x, C^S_y, V/rad (eq 4.26).
        thickness: actuator layer thickness h_a, m (1 where absent).
        present: 1.0 where the channel has a layer, else 0.0.
    """

    c: jax.Array
    moment: jax.Array
    sensor: jax.Array
    thickness: jax.Array
    present: jax.Array


def _signed_linear_integral(c0, c1, f0, f1, ell):
    """Exact ∫₀^ℓ sign(c(s)) f(s) ds for c, f linear on the wall (values at its ends)."""
    crosses = c0 * c1 < 0
    denom = jnp.where(crosses, c0 - c1, 1.0)
    t = jnp.where(crosses, c0 / denom, 0.5)
    ft = f0 + t * (f1 - f0)
    split = jnp.sign(c0) * t * ell * (f0 + ft) / 2 + jnp.sign(c1) * (1 - t) * ell * (ft + f1) / 2
    whole = jnp.sign(c0 + c1) * ell * (f0 + f1) / 2
    return jnp.where(crosses, split, whole)


def channel_coefficients(
    beam: Beam, layout: PiezoLayout, *, n_gauss: int = 2, section: SectionProperties | None = None
) -> ChannelCoefficients:
    """C11, C22 and the actuator/sensor coefficients of a layout on a (host) beam.

    Coordinates are measured from the pole of the adaptive section (host + piezo plies). Differentiable in
    every leaf of the beam and layout (thicknesses, ply angles, materials, points). ``section``: the adaptive
    beam's :class:`~jaxbeam.structure.section.SectionProperties` when the caller has it already (saves a second trace).
    """
    walls, index = adaptive_walls(beam, layout)
    sec = section_properties(beam.points, walls, n_gauss=n_gauss) if section is None else section
    P0 = sec.points
    P1 = jnp.roll(P0, -1, axis=0)
    d = P1 - P0
    ell = jnp.sqrt(jnp.sum(d * d, axis=1))
    cx, cy = d[:, 0] / ell, d[:, 1] / ell
    L = beam.length
    # every wall's A, B once, shared by both channels; for a uniform (CUS) layout the one shared laminate of
    # adaptive_beam, exactly as section_properties evaluates it (XLA then computes it once for both)
    shared = adaptive_beam(beam, layout).walls
    ls_all = wall_stiffness(shared, len(walls))
    wall_laminate = (lambda w: shared) if isinstance(shared, Laminate) else (lambda w: walls[w])  # noqa: E731
    c, cm, cs, ha, present = [], [], [], [], []
    for ch in CHANNELS:
        lay = layout.layer(ch)
        if lay is None:
            c.append(0.0), cm.append(0.0), cs.append(0.0), ha.append(1.0), present.append(0.0)
            continue
        # the covered walls, evaluated together as arrays over walls (one trace, not one per wall)
        ws = [w for w in range(len(walls)) if _covers(lay, w)]
        wi = np.array(ws)
        A_w, B_w = ls_all.A[wi], ls_all.B[wi]
        hoop = A_w[:, 0, 1] / A_w[:, 0, 0]  # A12/A11
        b12 = B_w[:, 0, 1] / A_w[:, 0, 0]  # B12/A11
        n_lo = jnp.stack([ply_interfaces(wall_laminate(w))[index[w][ch]] for w in ws])
        n_hi = jnp.stack([ply_interfaces(wall_laminate(w))[index[w][ch] + 1] for w in ws])
        h = n_hi - n_lo
        nm = 0.5 * (n_lo + n_hi)
        e31 = lay.material.e31
        # the sign coordinate (y for flap, x for chord) and the wall-direction cosine paired with it
        k_sign, tan = (1, cx[wi]) if ch == "flap" else (0, cy[wi])
        c0, c1, ew = P0[wi, k_sign], P1[wi, k_sign], ell[wi]
        if lay.channel == BOTH:
            _check_one_sign(c0, c1, ws, "y" if ch == "flap" else "x")
        # eq 4.1 (flap): y(1 − A12/A11) + dx/ds B12/A11 − dx/ds n_m ; eq 4.2 (chord) with x, dy/ds.
        # The chord moment about y is M_y = ∮ (x N_zz + dy/ds L_zz) ds, so its n-terms enter with +.
        sgn = -1.0 if ch == "flap" else 1.0
        off_a = sgn * tan * (nm - b12)
        CM = jnp.sum(e31 * h * _signed_linear_integral(c0, c1, c0 * (1 - hoop) + off_a, c1 * (1 - hoop) + off_a, ew))
        if layout.sensor_hoop:
            chi, off_s = 1 - hoop, off_a
        else:
            chi, off_s = 1.0, sgn * tan * nm
        sen = jnp.sum(e31 * _signed_linear_integral(c0, c1, c0 * chi + off_s, c1 * chi + off_s, ew))
        eps = lay.material.eps33
        h_a = jnp.asarray(lay.thickness, jnp.float64)
        # charge per unit rotation q/θ = Σ ē31 ∮σ g ds (D₃ averaged over the layer); C_p = ε̄33 L S / h_a
        CS = sen * h_a / (eps * L * jnp.sum(ew))
        c.append(CM * CS / h_a), cm.append(CM), cs.append(CS), ha.append(h_a), present.append(1.0)
    st = lambda v: jnp.stack([jnp.asarray(x, jnp.float64) for x in v])  # noqa: E731
    return ChannelCoefficients(c=st(c), moment=st(cm), sensor=st(cs), thickness=st(ha), present=st(present))


def _check_one_sign(c0, c1, walls, axis: str) -> None:
    """``ValueError`` when a wall of a ``"both"`` layer changes the sign of ``axis`` about the pole (concrete
    values only: one electrode per wall cannot give both signs; end points on the axis are allowed)."""
    a, b = concrete(c0), concrete(c1)
    if a is None or b is None:
        return
    a, b = np.asarray(a), np.asarray(b)
    size = max(np.max(np.abs(a)), np.max(np.abs(b)), 1e-300)
    crosses = (a * b < 0) & (np.minimum(np.abs(a), np.abs(b)) > 1e-9 * size)
    if np.any(crosses):
        bad = [walls[i] for i in np.flatnonzero(crosses)]
        raise ValueError(f"a {BOTH!r} piezo layer needs one sign of {axis} on every covered wall, but wall(s) {bad} "
                         f"cross {axis} = 0: use separate flap and chord layers (split electrodes) there")


def tip_rotation_vectors(model: str, n_terms: int, length) -> jax.Array:
    """F = [F_x, F_y] (N×2): θx(L) = F_xᵀ q, θy(L) = F_yᵀ q for the model's Galerkin coordinates.

    For the shearable and full models F_x = N_θx(1) in the θx block (docs/theory.md §5); for the unshearable
    model θx = −v_P', so F_x = −N'_vP(1)/L.
    """
    spec = get_model(model)
    N = len(spec.fields) * n_terms
    order = dict(spec.fields)
    offset = {name: k * n_terms for k, (name, _) in enumerate(spec.fields)}
    cols = []
    for target in (TX, TY):
        entries = [e for e in spec.velocities if e[0] == target]
        if not entries:
            raise ValueError(
                f"model {spec.name!r} has no bending rotations: piezo boundary-moment control needs the "
                "'shearable', 'unshearable' or 'full' model"
            )
        col = np.zeros(N)
        scale = []
        for _, field, p, coef in entries:
            col[offset[field] : offset[field] + n_terms] += coef * basis_values(n_terms, order[field], 1.0, p)[:, 0]
            scale.append(p)
        cols.append((col, scale[0]))
    L = jnp.asarray(length, jnp.float64)
    return jnp.stack([jnp.asarray(col) / L**p for col, p in cols], axis=1)


def control_matrix(c: jax.Array, F: jax.Array) -> jax.Array:
    """K_C = C11 F_x F_xᵀ + C22 F_y F_yᵀ (eq 4.36 as docs/theory.md §5 restores it), N m/rad in q units."""
    return (F * c[None, :]) @ F.T


# --- default layouts -----------------------------------------------------------------------------------

#: Default layouts of the thesis's example beams (PZT-4, both channels, on the outer surface):
#:
#: * ``"diamond-wing"``: a flap layer and a chord layer, each 0.5 mm, on all four walls (every diamond wall
#:   has a definite sign of x and of y); chord outermost. 1 mm of PZT-4 in all (docs/theory.md §5).
#: * ``"box-beam"``: a 0.1 mm flap layer on the flanges (walls 1 and 3, y = ±d) and a 0.1 mm chord layer on
#:   the webs (walls 0 and 2, x = ±b): the classical Librescu–Song arrangement.
DEFAULT_LAYOUTS = {
    "diamond-wing": dict(flap=dict(thickness=0.5e-3, walls=None), chord=dict(thickness=0.5e-3, walls=None)),
    "box-beam": dict(flap=dict(thickness=0.1e-3, walls=(1, 3)), chord=dict(thickness=0.1e-3, walls=(0, 2))),
}


def default_layout(example: str, *, material: PiezoMaterial | str = "PZT-4", thickness=None) -> PiezoLayout:
    """The documented default :data:`DEFAULT_LAYOUTS` layout of an example beam (``thickness`` overrides
    every layer's thickness, m)."""
    try:
        spec = DEFAULT_LAYOUTS[example]
    except KeyError:
        raise ValueError(f"no default piezo layout for {example!r}; known: {sorted(DEFAULT_LAYOUTS)}") from None
    layers = [
        piezo_layer(ch, spec[ch]["thickness"] if thickness is None else thickness, material, "outer", spec[ch]["walls"])
        for ch in CHANNELS
    ]
    return piezo_layout(layers)


__all__ = [
    "DEFAULT_LAYOUTS", "default_layout",
    "CHANNELS", "BOTH", "PiezoMaterial", "piezo_material", "piezo_material_reduced", "PZT4", "PZT5H",
    "PIEZO_MATERIALS", "get_piezo_material", "PiezoLayer", "PiezoLayout", "piezo_layer", "piezo_layout",
    "check_layer", "check_layout", "adaptive_walls", "adaptive_beam", "ChannelCoefficients",
    "channel_coefficients", "tip_rotation_vectors", "control_matrix",
]
