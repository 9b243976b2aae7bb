"""Named design parameters of any design: the variables a sweep, an optimizer or a sensitivity table can set.

A :class:`~jaxbeam.design.file.Design` (a DESIGN.toml, a built-in example, or one built in Python) offers every
quantity below by a plain identifier (usable as a CSV header, a Zarr or an OpenMDAO name). Walls are
numbered from 0 as in the polygon (wall i runs from vertex i to vertex i + 1) and in ``[piezo] walls``;
plies from 1, inner (n = −h/2) to outer (docs/theory.md §1, §11). Units are SI except angles (degrees).

=============================  =====  ==========================================================
name                           unit   sets
=============================  =====  ==========================================================
``ply_angle``                  deg    every ply of every wall (CUS [θ]_n when the plies start equal)
``ply_angle_{k}``              deg    ply k of every wall
``wall{i}_ply_angle``          deg    every ply of wall i
``wall{i}_ply_angle_{k}``      deg    ply k of wall i
``wall_thickness``             m      total host thickness of every wall (its plies scale together)
``wall{i}_thickness``          m      total host thickness of wall i
``ply_thickness_{k}``          m      ply k of every wall
``wall{i}_ply_thickness_{k}``  m      ply k of wall i
``width``, ``depth``           m      mid-line section size (``shape = "box"`` or ``"diamond"``)
``point{i}_x``, ``point{i}_y``  m      mid-line vertex i (any shape)
``length``                     m      span L
``E1`` … ``rho``               SI     a constant of the host material (designs with one host material)
``piezo_thickness``            m      every piezo layer
``{channel}_thickness``        m      the layer of ``flap`` or ``chord``
``kp``, ``kv``                 –, s   both channels' gains (K_p dimensionless, K_v in s)
``kp_{channel}``, ``kv_{ch…}``  –, s   one channel's gain
=============================  =====  ==========================================================

Every name has a physical domain (:func:`domain_of`): lengths, widths, depths and thicknesses > 0 m, velocity
gains ``kv*`` >= 0 s, moduli and the density > 0, ply angles, vertex coordinates, ``kp*`` and Poisson ratios
finite. PROBLEM/SWEEP files check their bounds and fixed values against it when they are parsed
(:mod:`optimize.config`); a concrete design is checked by its constructors.

When several names touch the same quantity the more specific one wins (``wall2_ply_angle_1`` over
``wall2_ply_angle`` over ``ply_angle_1`` over ``ply_angle``), so a general value can be refined. A total
wall thickness and a ply thickness on the same design, ``width``/``depth`` together with vertex
coordinates, or a gain together with its per-channel form are rejected (they would fight).

:func:`apply` is a pure, traceable function of the values: jit it, vmap it over designs, differentiate it.
Validate the concrete design (the design's constructors do) before transforming it.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping

import jax
import jax.numpy as jnp
import numpy as np

from jaxbeam.structure.beam import Beam
from jaxbeam.structure.laminate import Laminate
from jaxbeam.structure.materials import Orthotropic
from jaxbeam.structure.section import box_points, diamond_points

MATERIAL_CONSTANTS = Orthotropic.field_names
_MATERIAL_UNITS = {"E1": "Pa", "E2": "Pa", "E3": "Pa", "G12": "Pa", "G13": "Pa", "G23": "Pa",
                   "nu12": "-", "nu13": "-", "nu23": "-", "rho": "kg/m^3"}
_CHANNELS = ("flap", "chord")

_PATTERNS = [  # (regex, kind, unit): kinds are the quantity a name sets
    (r"ply_angle", "angle", "deg"),
    (r"ply_angle_(?P<k>[1-9]\d*)", "angle", "deg"),
    (r"wall(?P<i>0|[1-9]\d*)_ply_angle", "angle", "deg"),
    (r"wall(?P<i>0|[1-9]\d*)_ply_angle_(?P<k>[1-9]\d*)", "angle", "deg"),
    (r"wall_thickness", "wall_thickness", "m"),
    (r"wall(?P<i>0|[1-9]\d*)_thickness", "wall_thickness", "m"),
    (r"ply_thickness_(?P<k>[1-9]\d*)", "ply_thickness", "m"),
    (r"wall(?P<i>0|[1-9]\d*)_ply_thickness_(?P<k>[1-9]\d*)", "ply_thickness", "m"),
    (r"width|depth", "size", "m"),
    (r"point(?P<v>0|[1-9]\d*)_(?P<c>x|y)", "point", "m"),
    (r"length", "length", "m"),
    (r"E1|E2|E3|G12|G13|G23|nu12|nu13|nu23|rho", "material", None),
    (r"piezo_thickness", "piezo_thickness", "m"),
    (r"(?P<ch>flap|chord|both)_thickness", "piezo_thickness", "m"),
    (r"(?P<g>kp|kv)", "gain", None),
    (r"(?P<g>kp|kv)_(?P<ch>flap|chord)", "gain", None),
]
_COMPILED = [(re.compile(p + r"\Z"), kind, unit) for p, kind, unit in _PATTERNS]


@dataclasses.dataclass(frozen=True)
class Domain:
    """The physical domain of a design variable: finite values v with ``lower < v`` (``lower_open``) or
    ``lower <= v``, and ``v <= upper``; ``why`` says what leaving it means. Bounds are in the variable's unit."""

    lower: float = -math.inf
    upper: float = math.inf
    lower_open: bool = False
    why: str = ""

    def __contains__(self, value) -> bool:
        v = float(value)
        above = v > self.lower if self.lower_open else v >= self.lower
        return math.isfinite(v) and above and v <= self.upper

    def describe(self, unit: str = "") -> str:
        """The rule as text: ``"> 0 m"``, ``">= 0 s"``, ``"finite"``, ``"in [a, b]"``."""
        u = f" {unit}" if unit and unit != "-" else ""
        if self.lower == -math.inf and self.upper == math.inf:
            return "finite"
        if self.upper == math.inf:
            return f"{'>' if self.lower_open else '>='} {self.lower:g}{u}"
        return f"in {'(' if self.lower_open else '['}{self.lower:g}, {self.upper:g}]{u}"

    def check(self, what: str, value: float, unit: str = "", name: str | None = None) -> float:
        """``value`` as a float if it lies in the domain, else ``ValueError`` naming ``what`` (e.g. ``"[fixed]
        width"``), the value in ``unit`` and the rule: ``"[fixed] width = 0.0 m: width must be > 0 m (…)"``."""
        if value in self:
            return float(value)
        u = f" {unit}" if unit and unit != "-" else ""
        rule = f": {name} must be" if name else " must be"
        why = f" ({self.why})" if self.why else ""
        raise ValueError(f"{what} = {value!r}{u}{rule} {self.describe(unit)}{why}")


_FINITE = Domain()
_POSITIVE_SIZE = Domain(0.0, lower_open=True, why="a length, width, depth or thickness")
_DOMAINS = {  # kind → domain (material constants and gains depend on the name: see domain_of)
    "angle": _FINITE, "point": _FINITE,
    "wall_thickness": _POSITIVE_SIZE, "ply_thickness": _POSITIVE_SIZE, "size": _POSITIVE_SIZE,
    "length": _POSITIVE_SIZE, "piezo_thickness": _POSITIVE_SIZE,
}
#: E, G, rho > 0; a Poisson ratio's admissible range depends on the other constants (checked on the material)
_MATERIAL_DOMAINS = {
    **{c: Domain(0.0, lower_open=True, why="a modulus") for c in ("E1", "E2", "E3", "G12", "G13", "G23")},
    **{c: _FINITE for c in ("nu12", "nu13", "nu23")},
    "rho": Domain(0.0, lower_open=True, why="a density"),
}
_GAIN_DOMAINS = {"kp": _FINITE, "kv": Domain(0.0, why="K_v < 0 feeds energy in: negative damping")}


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One named design parameter: ``name``, ``unit`` (SI, angles in deg), current ``value`` (``None`` when
    the quantities it sets differ now, e.g. ``ply_angle`` of a [0/90] wall) and a ``description``."""

    name: str
    unit: str
    value: float | None
    description: str

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class _Name:
    name: str
    kind: str
    unit: str
    wall: int | None = None
    ply: int | None = None  # 0-based
    vertex: int | None = None
    coord: str | None = None
    channel: str | None = None
    gain: str | None = None

    @property
    def specificity(self) -> int:
        return (self.wall is not None) * 2 + (self.ply is not None)


def parse_name(name: str) -> _Name:
    """Split a parameter name into what it sets; ``ValueError`` for a name of no known form."""
    for rx, kind, unit in _COMPILED:
        m = rx.match(name)
        if m is None:
            continue
        g = m.groupdict()
        if kind == "material":
            unit = _MATERIAL_UNITS[name]
        if kind == "gain":
            unit = "-" if g["g"] == "kp" else "s"
        return _Name(
            name, kind, unit, wall=int(g["i"]) if g.get("i") is not None else None,
            ply=int(g["k"]) - 1 if g.get("k") is not None else None, vertex=int(g["v"]) if g.get("v") is not None else None,
            coord=g.get("c"), channel=g.get("ch"),
            gain=g.get("g"),
        )
    raise ValueError(f"design variable {name!r} has no known form; see `jaxbeam variables DESIGN.toml` for the names")


def unit_of(name: str) -> str:
    """The unit of a parameter name (``""`` for a name of no known form)."""
    try:
        return parse_name(name).unit
    except ValueError:
        return ""


def domain_of(name: str) -> Domain:
    """The physical domain of parameter ``name`` (``ValueError`` for a name of no known form): lengths, widths,
    depths and every thickness > 0 m; velocity gains ``kv*`` >= 0 s; moduli and density > 0; ply angles (deg),
    vertex coordinates (m), proportional gains ``kp*`` and Poisson ratios finite."""
    p = parse_name(name)
    if p.kind == "material":
        return _MATERIAL_DOMAINS[name]
    if p.kind == "gain":
        return _GAIN_DOMAINS[p.gain]
    return _DOMAINS[p.kind]


def check_in_domain(name: str, value: float, what: str | None = None) -> float:
    """``value`` (a float in ``name``'s unit) if it lies in :func:`domain_of` ``(name)``, else ``ValueError``
    naming ``what`` (e.g. ``"[fixed] width"``; default the name), the value, its unit and the rule."""
    return domain_of(name).check(what or name, value, unit_of(name), name)


# --- what a design offers --------------------------------------------------------------------------------


def _walls(beam: Beam) -> tuple[Laminate, ...]:
    V = int(np.shape(beam.points)[0])
    return (beam.walls,) * V if isinstance(beam.walls, Laminate) else tuple(beam.walls)


def _uniform(values) -> float | None:
    v = np.asarray(values, np.float64).ravel()
    return float(v[0]) if v.size and np.all(v == v[0]) else None


def _host_material(beam: Beam) -> Orthotropic | None:
    """The one host material of every ply of every wall (scalar leaves), or ``None``."""
    mats = [jax.tree.map(np.asarray, w.material) for w in _walls(beam)]
    first = jax.tree.map(lambda v: v.ravel()[0], mats[0])
    for m in mats:
        for f in MATERIAL_CONSTANTS:
            if not np.all(getattr(m, f) == getattr(first, f)):
                return None
    return first


def parameters(design) -> list[Parameter]:
    """Every named parameter ``design`` (a :class:`~jaxbeam.design.file.Design`) offers, with its value now."""
    b = design.beam
    walls = _walls(b)
    V = len(walls)
    n_min = min(w.n_plies for w in walls)
    deg = lambda w: np.rad2deg(np.asarray(w.angles))  # noqa: E731
    out = [Parameter("ply_angle", "deg", _uniform(np.concatenate([deg(w) for w in walls])),
                     "every ply of every wall (from s toward z)")]
    out += [Parameter(f"ply_angle_{k + 1}", "deg", _uniform([deg(w)[k] for w in walls]), f"ply {k + 1} of every wall")
            for k in range(n_min)]
    for i, w in enumerate(walls):
        out.append(Parameter(f"wall{i}_ply_angle", "deg", _uniform(deg(w)), f"every ply of wall {i}"))
        out += [Parameter(f"wall{i}_ply_angle_{k + 1}", "deg", float(deg(w)[k]), f"ply {k + 1} of wall {i}")
                for k in range(w.n_plies)]
    h = [float(np.sum(np.asarray(w.thicknesses))) for w in walls]
    out.append(Parameter("wall_thickness", "m", _uniform(h), "total host thickness of every wall (plies scale together)"))
    out += [Parameter(f"wall{i}_thickness", "m", h[i], f"total host thickness of wall {i}") for i in range(V)]
    out += [Parameter(f"ply_thickness_{k + 1}", "m", _uniform([np.asarray(w.thicknesses)[k] for w in walls]),
                      f"ply {k + 1} of every wall") for k in range(n_min)]
    for i, w in enumerate(walls):
        out += [Parameter(f"wall{i}_ply_thickness_{k + 1}", "m", float(np.asarray(w.thicknesses)[k]),
                          f"ply {k + 1} of wall {i}") for k in range(w.n_plies)]
    shape = design.shape
    if shape in ("box", "diamond"):
        sec = design.raw["section"]
        out.append(Parameter("width", "m", float(sec["width"]), f"mid-line width (x) of the {shape}"))
        out.append(Parameter("depth", "m", float(sec["depth"]), f"mid-line depth (y) of the {shape}"))
    for i, (x, y) in enumerate(np.asarray(design.raw_points())):
        out.append(Parameter(f"point{i}_x", "m", float(x), f"x of mid-line vertex {i}"))
        out.append(Parameter(f"point{i}_y", "m", float(y), f"y of mid-line vertex {i}"))
    out.append(Parameter("length", "m", float(b.length), "span L (clamped root z = 0, free tip z = L)"))
    mat = _host_material(b)
    if mat is not None:
        out += [Parameter(c, _MATERIAL_UNITS[c], float(getattr(mat, c)), f"host material constant {c}")
                for c in MATERIAL_CONSTANTS]
    if design.piezo is not None:
        lays = design.piezo.layers
        out.append(Parameter("piezo_thickness", "m", _uniform([np.asarray(lay.thickness) for lay in lays]),
                             "every piezo layer"))
        out += [Parameter(f"{lay.channel}_thickness", "m", float(lay.thickness), f"the {lay.channel} piezo layer")
                for lay in lays]
        g = design.gains()
        for name, unit, arr, what in (("kp", "-", g.kp, "proportional gain K_p"), ("kv", "s", g.kv, "velocity gain K_v")):
            arr = np.asarray(arr)
            out.append(Parameter(name, unit, _uniform(arr), f"{what}, both channels"))
            out += [Parameter(f"{name}_{ch}", unit, float(arr[c]), f"{what}, {ch} channel") for c, ch in enumerate(_CHANNELS)]
    return out


def independent_names(design) -> list[str]:
    """The finest non-overlapping parameters (for sensitivity tables): per-ply angles and thicknesses (per
    wall unless CUS), the section size or vertices, the span, the host material's constants and, with
    piezo layers, each layer's thickness and each channel's gains."""
    b = design.beam
    cus = isinstance(b.walls, Laminate)
    walls = _walls(b)
    if cus:
        names = [f"ply_angle_{k + 1}" for k in range(b.walls.n_plies)]
        names += [f"ply_thickness_{k + 1}" for k in range(b.walls.n_plies)]
    else:
        names = [f"wall{i}_ply_angle_{k + 1}" for i, w in enumerate(walls) for k in range(w.n_plies)]
        names += [f"wall{i}_ply_thickness_{k + 1}" for i, w in enumerate(walls) for k in range(w.n_plies)]
    if design.shape in ("box", "diamond"):
        names += ["width", "depth"]
    else:
        names += [f"point{i}_{c}" for i in range(len(walls)) for c in "xy"]
    names.append("length")
    if _host_material(b) is not None:
        names += list(MATERIAL_CONSTANTS)
    if design.piezo is not None:
        names += [f"{lay.channel}_thickness" for lay in design.piezo.layers]
        names += [f"{g}_{ch}" for g in ("kp", "kv") for ch in _CHANNELS]
    return names


def check_names(design, names) -> None:
    """``ValueError`` (one line naming it) for a name the design does not offer or a combination that fights."""
    offered = {p.name for p in parameters(design)}
    unknown = [n for n in names if n not in offered]
    if unknown:
        raise ValueError(
            f"unknown design variable(s) {unknown} for {design.source} (a {design.shape} of "
            f"{len(_walls(design.beam))} walls{', with piezo layers' if design.piezo is not None else ', no [piezo]'}); "
            f"`jaxbeam variables` lists them"
        )
    parsed = [parse_name(n) for n in names]
    kinds = {p.kind for p in parsed}
    if {"wall_thickness", "ply_thickness"} <= kinds:
        raise ValueError(f"give total wall thicknesses or ply thicknesses, not both: {sorted(names)}")
    if "size" in kinds and "point" in kinds:
        raise ValueError(f"give width/depth or vertex coordinates point{{i}}_x/y, not both: {sorted(names)}")
    for g in ("kp", "kv"):
        if g in names and any(n.startswith(g + "_") for n in names):
            raise ValueError(f"give {g} (both channels) or {g}_flap/{g}_chord, not both")
    if "piezo_thickness" in names and any(n.endswith("_thickness") and n.split("_")[0] in (*_CHANNELS, "both") for n in names):
        raise ValueError("give piezo_thickness (every layer) or flap_thickness/chord_thickness, not both")


# --- setting them ------------------------------------------------------------------------------------------


def _f64(v) -> jax.Array:
    return jnp.asarray(v, jnp.float64)


def apply(design, values: Mapping[str, jax.Array]):
    """``(beam, layout, gains)`` of ``design`` with the named ``values`` set (traceable; ``layout`` and
    ``gains`` are ``None`` without piezo layers). Names must be offered by the design (:func:`check_names`)."""
    parsed = sorted((parse_name(n) for n in values), key=lambda p: p.specificity)
    b = design.beam
    per_wall = any(p.wall is not None for p in parsed if p.kind in ("angle", "wall_thickness", "ply_thickness"))
    if isinstance(b.walls, Laminate) and not per_wall:
        walls, cus = [b.walls], True
    else:
        walls, cus = list(_walls(b)), False
    targets = lambda p: range(len(walls)) if (cus or p.wall is None) else [p.wall]  # noqa: E731

    for p in parsed:
        v = _f64(values[p.name])
        if p.kind == "angle":
            for i in targets(p):
                a = walls[i].angles
                a = jnp.full(jnp.shape(a), jnp.deg2rad(v)) if p.ply is None else jnp.asarray(a).at[p.ply].set(jnp.deg2rad(v))
                walls[i] = walls[i].replace(angles=a)
        elif p.kind == "wall_thickness":
            for i in targets(p):
                t = jnp.asarray(walls[i].thicknesses)
                walls[i] = walls[i].replace(thicknesses=t * (v / jnp.sum(t)))
        elif p.kind == "ply_thickness":
            for i in targets(p):
                walls[i] = walls[i].replace(thicknesses=jnp.asarray(walls[i].thicknesses).at[p.ply].set(v))
        elif p.kind == "material":
            for i in range(len(walls)):
                m = walls[i].material
                walls[i] = walls[i].replace(material=m.replace(**{p.name: jnp.broadcast_to(v, jnp.shape(getattr(m, p.name)))}))

    points = _points(design, values, parsed)
    length = _f64(values["length"]) if "length" in values else b.length
    beam = Beam(points=points, walls=walls[0] if cus else tuple(walls), length=length)

    layout = gains = None
    if design.piezo is not None:
        layout = design.piezo
        if "piezo_thickness" in values:
            layout = layout.with_thickness(_f64(values["piezo_thickness"]))
        for p in parsed:
            if p.kind == "piezo_thickness" and p.channel is not None:
                layout = layout.replace(layers=tuple(
                    lay.replace(thickness=_f64(values[p.name])) if lay.channel == p.channel else lay for lay in layout.layers
                ))
        g = design.gains()
        kp, kv = g.kp, g.kv
        for p in parsed:
            if p.kind != "gain":
                continue
            v = _f64(values[p.name])
            new = jnp.broadcast_to(v, (2,)) if p.channel is None else None
            cur = kp if p.gain == "kp" else kv
            cur = new if new is not None else jnp.asarray(cur).at[_CHANNELS.index(p.channel)].set(v)
            kp, kv = (cur, kv) if p.gain == "kp" else (kp, cur)
        gains = g.replace(kp=kp, kv=kv)
    return beam, layout, gains


def _points(design, values, parsed) -> jax.Array:
    b = design.beam
    if "width" in values or "depth" in values:
        sec = design.raw["section"]
        w = _f64(values.get("width", sec["width"]))
        d = _f64(values.get("depth", sec["depth"]))
        return (box_points if design.shape == "box" else diamond_points)(w, d)
    pts = b.points
    for p in parsed:
        if p.kind == "point":
            pts = jnp.asarray(pts).at[p.vertex, 0 if p.coord == "x" else 1].set(_f64(values[p.name]))
    return pts


# --- writing them back into a DESIGN.toml ------------------------------------------------------------------


def design_table(design, values: Mapping[str, float], analysis=None, solver=None) -> dict:
    """A complete DESIGN.toml dictionary of ``design`` with the named (concrete) ``values`` written in, and
    ``analysis`` (a :class:`~jaxbeam.structure.discretisation.Discretisation`) as its ``[analysis]`` table.

    Values are written where the file states them (the same floats, so TOML round-trips them exactly); a
    per-wall name on a CUS laminate turns it into per-wall lists, a vertex of a box or diamond turns the
    section into a polygon, a material constant into a ``[materials.NAME-design]`` copy, gains into
    ``[control] kp``/``kv`` = [flap, chord]."""
    import copy

    check_names(design, list(values))
    raw = copy.deepcopy(design.raw)
    parsed = sorted((parse_name(n) for n in values), key=lambda p: p.specificity)
    V = int(np.shape(design.beam.points)[0])
    lam = raw["laminate"]
    nested = isinstance(lam["angles_deg"], list) and all(isinstance(a, list) for a in lam["angles_deg"])
    per_wall = nested or isinstance(lam["material"], list) or any(
        p.wall is not None for p in parsed if p.kind in ("angle", "wall_thickness", "ply_thickness"))
    if per_wall:
        angles = [list(map(float, a)) for a in lam["angles_deg"]] if nested else [list(map(float, lam["angles_deg"]))] * V
        pt = lam["ply_thickness"]
        if not isinstance(pt, list):
            thick = [[float(pt)] * len(a) for a in angles]
        elif nested:
            thick = [list(map(float, t)) if isinstance(t, list) else [float(t)] * len(a) for t, a in zip(pt, angles)]
        else:
            thick = [list(map(float, pt))] * V
        angles, thick = [list(a) for a in angles], [list(t) for t in thick]
    else:
        angles = [list(map(float, lam["angles_deg"]))]
        pt = lam["ply_thickness"]
        thick = [list(map(float, pt)) if isinstance(pt, list) else [float(pt)] * len(angles[0])]
    walls_of = lambda p: range(len(angles)) if (not per_wall or p.wall is None) else [p.wall]  # noqa: E731

    for p in parsed:
        v = float(values[p.name])
        if p.kind == "angle":
            for i in walls_of(p):
                if p.ply is None:
                    angles[i] = [v] * len(angles[i])
                else:
                    angles[i][p.ply] = v
        elif p.kind == "wall_thickness":
            for i in walls_of(p):
                t = np.asarray(thick[i])
                thick[i] = (t * (v / np.sum(t))).tolist()
        elif p.kind == "ply_thickness":
            for i in walls_of(p):
                thick[i][p.ply] = v
        elif p.kind == "material":
            # a copy of each host material with the constant set: [materials.NAME-design]
            names = lam["material"] if isinstance(lam["material"], list) else [lam["material"]]
            rename = {nm: nm if nm.endswith("-design") else f"{nm}-design" for nm in names}
            for nm in set(names):
                table = raw.setdefault("materials", {}).get(rename[nm]) or _material_table(design.materials[nm])
                raw["materials"][rename[nm]] = {**table, p.name: v}
            lam["material"] = [rename[n] for n in names] if isinstance(lam["material"], list) else rename[names[0]]
        elif p.kind == "size":
            raw["section"][p.name] = v
        elif p.kind == "length":
            raw["beam"]["length"] = v
    if any(p.kind == "point" for p in parsed):
        pts = np.asarray(design.raw_points(), np.float64).tolist()
        for p in parsed:
            if p.kind == "point":
                pts[p.vertex][0 if p.coord == "x" else 1] = float(values[p.name])
        raw["section"] = {"shape": "polygon", "points": pts}
    lam["angles_deg"] = angles if per_wall else angles[0]
    lam["ply_thickness"] = thick if per_wall else thick[0]

    if design.piezo is not None:
        for p in parsed:
            if p.kind == "piezo_thickness":
                for ch in (*_CHANNELS, "both"):
                    if ch in raw["piezo"] and p.channel in (None, ch):
                        raw["piezo"][ch]["thickness"] = float(values[p.name])
        gains_given = [p for p in parsed if p.kind == "gain"]
        if gains_given:
            g = design.gains()
            kp, kv = np.asarray(g.kp, np.float64).tolist(), np.asarray(g.kv, np.float64).tolist()
            for p in gains_given:
                cur = kp if p.gain == "kp" else kv
                for c, ch in enumerate(_CHANNELS):
                    if p.channel in (None, ch):
                        cur[c] = float(values[p.name])
            ctrl = raw.setdefault("control", {})
            ctrl["kp"], ctrl["kv"] = kp, kv
    if analysis is not None:
        raw["analysis"] = analysis.as_table()
        raw.get("control", {}).pop("n_terms", None)
        if analysis.theory != "librescu-song" or "theory" in design.raw["section"]:
            raw["section"]["theory"] = analysis.theory  # the section theory lives in [section]
        else:
            raw["section"].pop("theory", None)
    if solver is not None:
        raw.setdefault("analysis", {}).update(solver.as_table())
    return raw


def _material_table(mat: Orthotropic) -> dict:
    return {c: float(np.asarray(getattr(mat, c)).ravel()[0]) for c in MATERIAL_CONSTANTS}


__all__ = ["design_table", "Parameter", "parameters", "independent_names", "check_names", "apply", "parse_name", "unit_of",
           "MATERIAL_CONSTANTS", "Domain", "domain_of", "check_in_domain"]
