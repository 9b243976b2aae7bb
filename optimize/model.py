"""Wing models: named design-variable values → jaxbeam design → outputs (frequencies, mass, damping, …).

A :class:`WingModel` is a small frozen (hashable, picklable) description of a parametrised design — any
DESIGN.toml (``design``: its tables as canonical JSON text, so the model is a value, not a file handle) or
one of the thesis's wings (``base``) — plus the discretisation and how many outputs it keeps. Its
:meth:`WingModel.outputs` is a pure JAX function of a name → value mapping: jit it, vmap it over designs,
differentiate it, rebuild it in a worker process.

The variable names are those of :mod:`jaxbeam.design.parameters` (``ply_angle``, ``wall{i}_ply_angle_{k}``,
``wall{i}_thickness``, ``point{i}_x``, ``width``, ``length``, ``piezo_thickness``, ``kv_flap``, …;
``jaxbeam variables DESIGN.toml`` lists a design's), plus **links**: a link ``name = {member: coefficient}``
is a new variable that sets each member to coefficient × value (e.g. a CAS angle
``cas_theta = {wall1_ply_angle = 1.0, wall3_ply_angle = -1.0}``); all members of a link share one unit.

Outputs: ``frequencies`` [rad/s] (the ``n_frequencies`` lowest of the free-vibration model of the host, or
of the adaptive beam at zero gain when ``piezo``) and ``mass`` [kg] (b1·L, host + piezo); without piezo also
``mode_vectors`` (the M-orthonormal Galerkin coordinates of those modes, for mode tracking along sweeps).
With ``piezo`` also ``damping`` (ξ, eq 4.45), ``damped_frequencies`` [rad/s] of the ``n_frequencies`` lowest
closed-loop modes and ``max_real_part`` [1/s] (> 0: unstable).

**Solver.** The closed loop is solved by the reduced model of :mod:`jaxbeam.control.reduced` by default
(``solver = "reduced"``: the m lowest undamped modes plus p static-correction orders, 2m + 4p states instead
of 2N; the benchmark's path), or by the full 2N-state reference (``solver = "full"``). Accuracy at the
user paths' n_terms is tested against the full solution (tests/test_user_path.py, docs/theory.md §8).
``max_real_part`` of the reduced model is taken over its 2m + 4p eigenvalues: a divergence (static)
instability is reproduced exactly (the static-correction basis spans K⁻¹F, so the reduced static tip
flexibility equals the full one), and with dissipative feedback (K_v·C ≥ 0 on both channels) no truncated
mode can be destabilised (the feedback only removes energy), so the reduced and full stability decisions
agree there; for anti-dissipative feedback on one channel only, use ``solver = "full"``.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math

import jax
import jax.numpy as jnp

import jaxbeam
from jaxbeam.cases.examples import EXAMPLES, N_PLIES
from jaxbeam.control.closed_loop import adaptive_system, closed_loop_of_system
from jaxbeam.control.reduced import DEFAULT_N_STATIC, modal_inputs, reduced_closed_loop_of_modes
from jaxbeam.control.solver import Solver, retained_modes_for
from jaxbeam.design.file import example_raw, parse_design
from jaxbeam.design.parameters import apply, check_names, parameters, unit_of
from jaxbeam.status import INVALID, OK, UNRESOLVED
from jaxbeam.structure.discretisation import DEFAULT_N_TERMS, DEFAULT_THEORY, Discretisation, warn_dropped
from jaxbeam.structure.domain import violations
from jaxbeam.structure.galerkin import get_model
from jaxbeam.structure.materials import get_material
from jaxbeam.structure.piezo import adaptive_beam


@functools.lru_cache(maxsize=64)
def _parsed(text: str, source: str):
    """The validated design of canonical JSON ``text``: built eagerly even when first asked for inside a
    trace (its arrays are constants, never tracers of that trace)."""
    with jax.ensure_compile_time_eval():
        return parse_design(json.loads(text), source=source)


def canonical(raw: dict) -> str:
    """Canonical JSON text of a DESIGN.toml's tables (the model's value identity)."""
    return json.dumps(raw, sort_keys=True, separators=(",", ":"))


@functools.lru_cache(maxsize=64)
def _warn_dropped(text: str, source: str, model: str, theory: str) -> None:
    """Warn (once per design, model and theory) when the model drops couplings of the design's section."""
    warn_dropped(_parsed(text, source).beam, model, source, stacklevel=4, theory=theory)


@dataclasses.dataclass(frozen=True)
class WingModel:
    """A parametrised design and its discretisation.

    Attributes:
        base: a thesis wing (``"diamond-wing"`` or ``"box-beam"``: [θ]_n graphite-epoxy walls, the default
            piezo layout of :func:`jaxbeam.structure.piezo.default_layout`) when ``design`` is not given.
        n_terms: Galerkin terms per field (static); default the design's ``[analysis]`` value, else
            :data:`jaxbeam.structure.discretisation.DEFAULT_N_TERMS` (10).
        n_frequencies: how many of the lowest frequencies to output.
        n_plies, material: plies and built-in material of a ``base`` wing.
        piezo: compute the closed loop (needs piezo layers); default: whether the design has ``[piezo]``
            (``False`` for ``base`` models, which then use the default layout when ``True``).
        piezo_thickness: layer thickness (m) of a ``base`` wing when not a design variable; ``None`` = default.
        design: canonical JSON of a DESIGN.toml's tables (see :meth:`from_design`).
        source: where the design came from (for messages and reports).
        model: Galerkin model name; default the design's ``[analysis]`` model, else ``"shearable"``.
        theory: section theory, ``"librescu-song"`` or ``"shear-flow"`` (docs/theory.md §10); default the
            design's ``[section] theory``, else ``"librescu-song"``.
        tip_load: ``(F_x, F_y, F_z, M_x, M_y, M_z)`` static tip load (N, N m right-handed about x, y, z); when given,
            the outputs include ``tip_twist``, φ(L) in rad under it (wash-in > 0, wash-out < 0 about +z;
            :func:`jaxbeam.dynamics.static.tip_twist`, the host beam with its piezo plies as structure). Needs a model
            with φ (``"full"``, ``"extension-twist"``).
        links: ``((name, ((member, coefficient), …)), …)`` linked variables.
        solver: closed-loop solver with piezo, ``"reduced"`` or ``"full"`` (see the module docstring); default
            the design's ``[analysis] solver``, else ``"reduced"``.
        retained_modes, static_orders: the reduced model's m and p; default m = max(8, n_frequencies + 4
            rounded up to even) (even: the diamond's double pairs stay together), p = 2.

    A model is a value (hashable, picklable, equal to its unpickled copy) and is called as
    ``model(values)`` (:meth:`outputs`): pass the model itself, not the bound method, to sweeps and problems,
    so compiled functions are found again in worker processes.
    """

    base: str | None = None
    n_terms: int | None = None
    n_frequencies: int = 4
    n_plies: int = N_PLIES
    material: str = "graphite-epoxy-table-3.1"
    piezo: bool | None = None
    piezo_thickness: float | None = None
    design: str | None = None
    source: str = ""
    model: str | None = None
    theory: str | None = None
    tip_load: tuple | None = None
    links: tuple = ()
    solver: str | None = None
    retained_modes: int | None = None
    static_orders: int | None = None

    def __post_init__(self):
        set_ = functools.partial(object.__setattr__, self)
        if self.design is not None and self.base is not None:  # dataclasses.replace of a base model
            derived = canonical(example_raw(self.base, 0.0, n_plies=self.n_plies, material=self.material,
                                            piezo=bool(self.piezo), piezo_thickness=self.piezo_thickness))
            if self.design != derived:
                raise ValueError(f"give a base design ({self.base!r}) or a design file, not both")
            set_("design", None)
        if self.design is None:
            base = "diamond-wing" if self.base is None else self.base
            if base not in EXAMPLES:
                raise ValueError(f"unknown base design {base!r}; choose one of {sorted(EXAMPLES)}")
            get_material(self.material)
            if self.n_plies < 1:
                raise ValueError(f"n_plies={self.n_plies!r} must be >= 1")
            set_("base", base)
            set_("piezo", bool(self.piezo))
            raw = example_raw(base, 0.0, n_plies=self.n_plies, material=self.material,
                              piezo=self.piezo, piezo_thickness=self.piezo_thickness)
            set_("design", canonical(raw))
            set_("source", self.source or f"example {base}")
            default_terms = DEFAULT_N_TERMS
        else:
            if self.base is not None:
                raise ValueError(f"give a base design ({self.base!r}) or a design file, not both")
            d = self._design()
            if self.piezo is None:
                set_("piezo", d.piezo is not None)
            elif self.piezo and d.piezo is None:
                raise ValueError(f"piezo = true, but {self.source or 'the design'} has no [piezo] table")
            default_terms = d.analysis.n_terms if d.analysis is not None else DEFAULT_N_TERMS
        d = self._design()
        if self.n_terms is None:
            set_("n_terms", default_terms)
        if self.model is None:
            set_("model", d.analysis.model if d.analysis is not None else "shearable")
        if self.theory is None:
            set_("theory", d.analysis.theory if d.analysis is not None else DEFAULT_THEORY)
        Discretisation(self.model, self.n_terms, theory=self.theory)  # validates all three
        self._check_tip_load()
        if self.n_frequencies < 1:
            raise ValueError(f"n_frequencies={self.n_frequencies!r} must be >= 1")
        self._check_solver()
        set_("links", tuple((str(n), tuple((str(m), float(c)) for m, c in members)) for n, members in self.links))
        self._check_links()
        _warn_dropped(self.design, self.source, self.model, self.theory)

    def _check_tip_load(self) -> None:
        if self.tip_load is None:
            return
        from jaxbeam.dynamics.static import present_components

        load = tuple(float(v) for v in self.tip_load)
        if len(load) != 6 or not all(math.isfinite(v) for v in load) or not any(load):
            raise ValueError(f"tip_load = {list(self.tip_load)!r} must be six finite numbers, not all zero "
                             "(F_x, F_y, F_z in N; M_x, M_y, M_z in N m, right-handed)")
        if "phi" not in present_components(self.model):
            raise ValueError(f"tip_load: the tip twist needs a model with twist, not {self.model!r}; "
                             "set [model] model = 'full'")
        object.__setattr__(self, "tip_load", load)

    def _check_solver(self) -> None:
        set_ = functools.partial(object.__setattr__, self)
        if self.solver is None:
            chosen = self._design().solver or Solver()
            set_("solver", chosen.name)
            if self.retained_modes is None and self.static_orders is None and chosen.name == "reduced":
                set_("retained_modes", chosen.retained_modes)
                set_("static_orders", chosen.static_orders)
        Solver(self.solver, self.retained_modes, self.static_orders)  # validates
        if self.solver == "full":
            return
        k = self.n_frequencies
        if self.retained_modes is None:
            set_("retained_modes", retained_modes_for(k))
        if self.static_orders is None:
            set_("static_orders", DEFAULT_N_STATIC)
        m, p = self.retained_modes, self.static_orders
        if k > m:
            raise ValueError(f"n_frequencies={k} exceeds retained_modes={m}: the reduced model resolves only modes "
                             "well below its truncation")
        if self.piezo:
            n = len(get_model(self.model).fields) * self.n_terms
            if m + 2 * p > n:
                raise ValueError(f"retained_modes + 2 static_orders = {m + 2 * p} exceeds the {n} degrees of freedom "
                                 f"of the {self.model} model at n_terms = {self.n_terms}; raise n_terms or use "
                                 "solver = 'full'")

    def __call__(self, values: dict) -> dict[str, jax.Array]:
        """:meth:`outputs` (the model as a value-hashable callable)."""
        return self.outputs(values)

    @classmethod
    def from_design(cls, design, **kw) -> WingModel:
        """A model of a loaded :class:`~jaxbeam.design.file.Design` (e.g. :func:`jaxbeam.design.file.load_design`)."""
        return cls(design=canonical(design.raw), source=kw.pop("source", design.source), **kw)

    def _design(self):
        return _parsed(self.design, self.source)

    @property
    def discretisation(self) -> Discretisation:
        return Discretisation(self.model, self.n_terms, theory=self.theory)

    @property
    def solver_choice(self) -> Solver:
        """The closed-loop solver as a :class:`~jaxbeam.control.solver.Solver` (what ``optimum.toml`` records)."""
        return Solver(self.solver, self.retained_modes, self.static_orders)

    # --- variables ----------------------------------------------------------------------------------

    def _check_links(self) -> None:
        d = self._design()
        offered = {p.name for p in parameters(d)}
        seen = {}
        for name, members in self.links:
            if not name.isidentifier() or name in offered:
                raise ValueError(f"link {name!r} must be a new identifier (not a design variable's name)")
            if not members:
                raise ValueError(f"link {name!r} has no members")
            check_names(d, [m for m, _ in members])
            units = {unit_of(m) for m, _ in members}
            if len(units) > 1:
                raise ValueError(f"link {name!r} mixes units {sorted(units)}: {[m for m, _ in members]}")
            for m, _ in members:
                if m in seen:
                    raise ValueError(f"{m!r} is a member of both links {seen[m]!r} and {name!r}")
                seen[m] = name

    def link_unit(self, name: str) -> str:
        for n, members in self.links:
            if n == name:
                return unit_of(members[0][0])
        return unit_of(name)

    def known_variables(self) -> tuple[str, ...]:
        names = tuple(p.name for p in parameters(self._design()))
        return names + tuple(n for n, _ in self.links)

    def check_names(self, names) -> None:
        names = list(names)
        links = dict(self.links)
        direct = [n for n in names if n not in links]
        unknown = [n for n in direct if n not in set(self.known_variables())]
        if unknown:
            check_names(self._design(), unknown)  # raises, naming them
        members = [m for n in names if n in links for m, _ in links[n]]
        clash = sorted(set(members) & set(direct))
        if clash:
            raise ValueError(f"variable(s) {clash} are set both directly and through a link")
        check_names(self._design(), direct + members)

    def expand(self, values: dict) -> dict:
        """``values`` with every link replaced by its members (coefficient × value)."""
        links = dict(self.links)
        out = {k: v for k, v in values.items() if k not in links}
        for n, members in self.links:
            if n in values:
                out.update({m: c * values[n] for m, c in members})
        return out

    # --- the design at given values ----------------------------------------------------------------

    def parts(self, values: dict):
        """``(beam, layout, gains)`` for these values (traceable; layout and gains ``None`` without piezo)."""
        return apply(self._design(), self.expand(values))

    def beam(self, values: dict):
        return self.parts(values)[0]

    def layout(self, values: dict):
        return self.parts(values)[1]

    def gains(self, values: dict):
        return self.parts(values)[2]

    @property
    def nominal_parts(self):
        """``(beam, layout, gains)`` of the design as written (concrete, validated): the stand-in that
        :meth:`outputs` computes on in place of a design outside the domain (double-where pattern)."""
        with jax.ensure_compile_time_eval():
            return self.parts({})

    def outputs(self, values: dict) -> dict[str, jax.Array]:
        """Frequencies (rad/s), mass (kg), with piezo damping factors, and the design's ``status`` and
        ``invalid_reason`` (:mod:`jaxbeam.status`).

        A design outside the physical domain (:func:`jaxbeam.structure.domain.violations`, evaluated on
        traced values too) or with an unresolved eigenproblem is ``invalid``: every numeric output is NaN.
        Its numbers are computed on the nominal design instead (:attr:`nominal_parts`), so its gradients
        are zero, never NaN, and no NaN reaches a batch's valid designs.
        """
        parts = self.parts(values)
        bits = violations(*parts)
        inside = bits == 0
        parts = jax.tree.map(lambda x, x0: jnp.where(inside, x, x0), parts, self.nominal_parts)
        out = self._outputs(*parts)
        reason = bits | out.pop("invalid_reason")
        status = jnp.where(inside, out.pop("status"), INVALID).astype(jnp.int32)
        valid = reason == 0
        out = {k: jnp.where(valid, v, jnp.nan) for k, v in out.items()}
        return {**out, "status": status, "invalid_reason": reason}

    def _outputs(self, b, layout, g) -> dict[str, jax.Array]:
        out = self._dynamic_outputs(b, layout, g)
        if self.tip_load is not None:
            from jaxbeam.dynamics.static import TipLoad, tip_twist
            from jaxbeam.structure.assembled import structure_of

            s = structure_of(b, layout if self.piezo else None, self.discretisation)
            out["tip_twist"] = tip_twist(s, TipLoad.from_right_handed(*self.tip_load))
        return out

    def _dynamic_outputs(self, b, layout, g) -> dict[str, jax.Array]:
        k = self.n_frequencies
        if not self.piezo:
            m = jaxbeam.modes(b, n_terms=self.n_terms, model=self.model, theory=self.theory)
            ok = m.resolved
            return {"frequencies": m.frequencies[:k], "mass": b.section().b[0] * b.length,
                    "mode_vectors": m.vectors[:, :k],
                    "status": jnp.where(ok, OK, INVALID), "invalid_reason": jnp.where(ok, 0, UNRESOLVED)}
        if self.solver == "reduced":
            lam, B, c = modal_inputs(b, layout, n_terms=self.n_terms, model=self.model, theory=self.theory)
            cl = reduced_closed_loop_of_modes(lam, B, c, g, n_modes=self.retained_modes, n_keep=k,
                                              n_static=self.static_orders)
            ab = adaptive_beam(b, layout)
            mass = ab.section().b[0] * ab.length  # the same section as modal_inputs' (one evaluation after CSE)
        else:
            sys = adaptive_system(b, layout, n_terms=self.n_terms, model=self.model,  # one section: M, K, C, mass
                                  theory=self.theory)
            cl = closed_loop_of_system(sys, g, k)
            mass = sys.mass
        return {
            "frequencies": cl.open_loop_frequencies[:k],
            "mass": mass,
            "damping": cl.damping,
            "damped_frequencies": cl.damped_frequencies,
            "max_real_part": cl.max_real_part,
            "status": cl.status,
            "invalid_reason": cl.invalid_reason,
        }
