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
"""

from __future__ import annotations

import dataclasses
import functools
import json

import jax

import jaxbeam
from jaxbeam.cases.examples import EXAMPLES, N_PLIES
from jaxbeam.control.closed_loop import adaptive_system, closed_loop_of_system
from jaxbeam.design.file import example_raw, parse_design
from jaxbeam.design.parameters import apply, check_names, parameters, unit_of
from jaxbeam.structure.discretisation import DEFAULT_N_TERMS, Discretisation, warn_dropped
from jaxbeam.structure.materials import get_material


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
def _warn_dropped(text: str, source: str, model: str) -> None:
    """Warn (once per design and model) when the model drops couplings of the design's section."""
    warn_dropped(_parsed(text, source).beam, model, source, stacklevel=4)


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
        links: ``((name, ((member, coefficient), …)), …)`` linked variables.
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
    links: tuple = ()

    def __post_init__(self):
        set_ = functools.partial(object.__setattr__, self)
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
        Discretisation(self.model, self.n_terms)  # validates both
        if self.n_frequencies < 1:
            raise ValueError(f"n_frequencies={self.n_frequencies!r} must be >= 1")
        set_("links", tuple((str(n), tuple((str(m), float(c)) for m, c in members)) for n, members in self.links))
        self._check_links()
        _warn_dropped(self.design, self.source, self.model)

    @classmethod
    def from_design(cls, design, **kw) -> WingModel:
        """A model of a loaded :class:`~jaxbeam.design.file.Design` (e.g. :func:`jaxbeam.design.file.load_design`)."""
        return cls(design=canonical(design.raw), source=kw.pop("source", design.source), **kw)

    def _design(self):
        return _parsed(self.design, self.source)

    @property
    def discretisation(self) -> Discretisation:
        return Discretisation(self.model, self.n_terms)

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

    def outputs(self, values: dict) -> dict[str, jax.Array]:
        """Frequencies (rad/s), mass (kg) and, with piezo, damping factors of a design."""
        b, layout, g = self.parts(values)
        k = self.n_frequencies
        if not self.piezo:
            m = jaxbeam.modes(b, n_terms=self.n_terms, model=self.model)
            return {"frequencies": m.frequencies[:k], "mass": b.section().b[0] * b.length,
                    "mode_vectors": m.vectors[:, :k]}
        sys = adaptive_system(b, layout, n_terms=self.n_terms, model=self.model)  # one section for M, K, C, mass
        cl = closed_loop_of_system(sys, g, k)
        return {
            "frequencies": cl.open_loop_frequencies[:k],
            "mass": sys.mass,
            "damping": cl.damping,
            "damped_frequencies": cl.damped_frequencies,
            "max_real_part": cl.max_real_part,
        }
