"""Wing models: design-variable values → jaxbeam design → outputs (frequencies, mass, …).

A :class:`WingModel` is a small frozen (hashable, picklable) description — which thesis beam it starts
from and how many Galerkin terms and outputs it uses — whose :meth:`WingModel.outputs` is a pure JAX
function of a name → value mapping, so it can be jit-compiled, vmapped over designs, differentiated and
rebuilt in a worker process.

Variable names a wing model understands (units in brackets):

* ``ply_angle`` [deg] — CUS [θ]_n, every ply; or ``ply_angle_1`` … ``ply_angle_n`` per ply (inner → outer)
* ``wall_thickness`` [m] — total host wall thickness (plies scale together)
* ``width``, ``depth`` [m] — mid-line section dimensions; ``length`` [m] — span

* with ``piezo=True`` (full-span PZT layers, flap and chord channels, :mod:`jaxbeam.piezo`):
  ``kp``, ``kv`` — both channels [–, s]; or ``kp_flap``, ``kp_chord``, ``kv_flap``, ``kv_chord``;
  ``piezo_thickness`` [m] — every layer

Outputs: ``frequencies`` [rad/s] (the ``n_frequencies`` lowest of the free-vibration model of the host, or
of the adaptive beam at zero gain when ``piezo=True``) and ``mass`` [kg] (b1·L, host + piezo); without piezo also ``mode_vectors`` (the M-orthonormal Galerkin coordinates of
those modes, for mode tracking along sweeps). With
``piezo=True`` also ``damping`` (ξ, eq 4.45), ``damped_frequencies`` [rad/s] of the ``n_frequencies`` lowest
closed-loop modes and ``max_real_part`` [1/s] (> 0: unstable).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

import jaxbeam
from jaxbeam.beam import Beam, box_beam, diamond_beam
from jaxbeam.closed_loop import Gains, adaptive_system, closed_loop_of_system
from jaxbeam.examples import BOX, DIAMOND, N_PLIES
from jaxbeam.laminate import Laminate
from jaxbeam.materials import get_material
from jaxbeam.piezo import default_layout

GEOMETRY = {"box-beam": BOX, "diamond-wing": DIAMOND}
GEOMETRY_VARIABLES = ("ply_angle", "wall_thickness", "width", "depth", "length")
CONTROL_VARIABLES = ("kp", "kv", "kp_flap", "kp_chord", "kv_flap", "kv_chord", "piezo_thickness")


@dataclasses.dataclass(frozen=True)
class WingModel:
    """A parametrised thesis wing (``"diamond-wing"`` or ``"box-beam"``), [θ]_n graphite-epoxy walls.

    Attributes:
        base: which thesis beam supplies every value a design does not set.
        n_terms: Galerkin terms per field (static).
        n_frequencies: how many of the lowest frequencies to output.
        n_plies: plies in the wall.
        material: built-in material name.
        piezo: add the base design's default piezo layout (:func:`jaxbeam.piezo.default_layout`) and
            compute the closed loop.
        piezo_thickness: layer thickness (m) when not a design variable; ``None`` = the layout default.
    """

    base: str = "diamond-wing"
    n_terms: int = 8
    n_frequencies: int = 4
    n_plies: int = N_PLIES
    material: str = "graphite-epoxy-table-3.1"
    piezo: bool = False
    piezo_thickness: float | None = None

    def __post_init__(self):
        if self.base not in GEOMETRY:
            raise ValueError(f"unknown base design {self.base!r}; choose one of {sorted(GEOMETRY)}")
        if self.n_terms < 1:
            raise ValueError(f"n_terms={self.n_terms!r} must be >= 1")
        get_material(self.material)

    def known_variables(self) -> tuple[str, ...]:
        names = GEOMETRY_VARIABLES + tuple(f"ply_angle_{k + 1}" for k in range(self.n_plies))
        return names + (CONTROL_VARIABLES if self.piezo else ())

    def check_names(self, names) -> None:
        unknown = sorted(set(names) - set(self.known_variables()))
        if unknown:
            raise ValueError(f"unknown design variable(s) {unknown}; a wing model knows {list(self.known_variables())}")
        if "ply_angle" in names and any(n.startswith("ply_angle_") for n in names):
            raise ValueError("give either ply_angle (all plies) or ply_angle_k per ply, not both")

    def beam(self, values: dict) -> Beam:
        """The jaxbeam design for these values (traceable)."""
        geo = GEOMETRY[self.base]
        get = lambda k: jnp.asarray(values.get(k, geo[k]), jnp.float64)  # noqa: E731
        if "ply_angle" in values:
            angles = jnp.full((self.n_plies,), jnp.asarray(values["ply_angle"], jnp.float64))
        else:
            angles = jnp.stack(
                [jnp.asarray(values.get(f"ply_angle_{k + 1}", 0.0), jnp.float64) for k in range(self.n_plies)]
            )
        h = jnp.asarray(values.get("wall_thickness", geo["thickness"]), jnp.float64)
        lam = Laminate(
            angles=jnp.deg2rad(angles),
            thicknesses=jnp.full((self.n_plies,), h / self.n_plies),
            material=get_material(self.material).stack(self.n_plies),
        )
        make = box_beam if self.base == "box-beam" else diamond_beam
        return make(get("width"), get("depth"), lam, get("length"))

    def layout(self, values: dict):
        """The piezo layout (traceable thickness)."""
        lay = default_layout(self.base)
        t = values.get("piezo_thickness", self.piezo_thickness)
        return lay if t is None else lay.with_thickness(jnp.asarray(t, jnp.float64))

    def gains(self, values: dict):
        def channel(kind):
            both = jnp.asarray(values.get(kind, 0.0), jnp.float64)
            return jnp.stack([jnp.asarray(values.get(f"{kind}_{c}", both), jnp.float64) for c in ("flap", "chord")])

        return Gains(kp=channel("kp"), kv=channel("kv"))

    def outputs(self, values: dict) -> dict[str, jax.Array]:
        """Frequencies (rad/s), mass (kg) and, with piezo, damping factors of a design."""
        b = self.beam(values)
        k = self.n_frequencies
        if not self.piezo:
            m = jaxbeam.modes(b, n_terms=self.n_terms)
            return {"frequencies": m.frequencies[:k], "mass": b.section().b[0] * b.length,
                    "mode_vectors": m.vectors[:, :k]}
        layout = self.layout(values)
        sys = adaptive_system(b, layout, n_terms=self.n_terms)  # one section for M, K, C and the mass
        cl = closed_loop_of_system(sys, self.gains(values), k)
        return {
            "frequencies": cl.open_loop_frequencies[:k],
            "mass": sys.mass,
            "damping": cl.damping,
            "damped_frequencies": cl.damped_frequencies,
            "max_real_part": cl.max_real_part,
        }
