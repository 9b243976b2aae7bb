"""DESIGN.toml: a beam design as a file, validated strictly (unknown or missing keys are errors).

Format (all SI; angles in degrees)::

    [materials.NAME]        # optional when a built-in material is used
    E1 = 206.75e9           # Pa   (E2, E3 likewise)
    G12 = 3.10e9            # Pa   (G13, G23 likewise)
    nu12 = 0.25             # major Poisson ratios, eps_j = -nu_ij sigma_i / E_i (nu13, nu23 likewise)
    rho = 1528.15           # kg/m^3

    [section]
    shape = "box"           # "box" | "diamond" | "polygon"
    width = 0.0254          # m, mid-line (box, diamond)
    depth = 0.00508         # m, mid-line (box, diamond)
    # points = [[x, y], ...]  # m, mid-line, counter-clockwise (polygon)
    # theory = "shear-flow"   # optional section theory: "librescu-song" (default, the thesis's) | "shear-flow"

    [laminate]              # CUS: the same laminate on every wall, in each wall's (s, z, n) frame
    material = "graphite-epoxy-table-3.1"   # a [materials.NAME] or a built-in name
    angles_deg = [30, 30, 30, 30, 30, 30]    # from s toward z, inner (n = -h/2) to outer
    ply_thickness = 0.000169333              # m, one value or one per ply

    [beam]
    length = 0.254          # m

Optional ``[piezo]`` and ``[control]`` tables are handed to :mod:`jaxbeam.design.control_tables` when it is
installed (piezoelectric layers and feedback gains).
"""

from __future__ import annotations

import contextlib
import dataclasses
from pathlib import Path
from typing import Any

from jaxbeam.cases.examples import BOX, DIAMOND, EXAMPLES, N_PLIES
from jaxbeam.io.toml import check_keys, number, numbers, positive, read_toml
from jaxbeam.structure.beam import Beam, box_beam, diamond_beam
from jaxbeam.structure.beam import beam as make_beam
from jaxbeam.structure.laminate import laminate
from jaxbeam.structure.materials import MATERIALS, Orthotropic, orthotropic

_TOP = {"materials", "section", "laminate", "beam", "piezo", "control", "analysis"}
_MATERIAL_KEYS = ("E1", "E2", "E3", "G12", "G13", "G23", "nu12", "nu13", "nu23", "rho")
_SECTION_KEYS = {"box": ("shape", "width", "depth"), "diamond": ("shape", "width", "depth"), "polygon": ("shape", "points")}
_LAMINATE_KEYS = ("material", "angles_deg", "ply_thickness")
_BEAM_KEYS = ("length",)


@dataclasses.dataclass(frozen=True)
class Design:
    """A loaded design: the :class:`~jaxbeam.structure.beam.Beam`, the materials it may name, the parsed TOML
    (``raw``), and the parsed ``[piezo]``/``[control]`` tables (``None`` when absent)."""

    beam: Beam
    raw: dict[str, Any]
    materials: dict[str, Orthotropic]
    source: str
    piezo: Any = None
    control: Any = None
    analysis: Any = None
    solver: Any = None

    @property
    def shape(self) -> str:
        """``"box"``, ``"diamond"`` or ``"polygon"``."""
        return self.raw["section"]["shape"]

    def raw_points(self):
        """The mid-line vertices as built (m, counter-clockwise; box and diamond ones from width and depth)."""
        return self.beam.points

    def gains(self):
        """The design's feedback gains (``[control]``, else zero)."""
        from jaxbeam.control.closed_loop import gains

        return self.control.gains if self.control is not None else gains()


@contextlib.contextmanager
def errors_named(source: str):
    """Re-raise a ``ValueError`` of the block with ``source`` (a file name) in front: ``"DESIGN.toml: [beam] …"``
    (once: a message that already starts with it is passed on as is)."""
    try:
        yield
    except ValueError as err:
        if str(err).startswith(f"{source}: "):
            raise
        raise ValueError(f"{source}: {err}") from err


def parse_design(data: dict[str, Any], source: str = "<dict>") -> Design:
    """Validate a parsed DESIGN.toml dictionary and build the design; every ``ValueError`` names ``source``."""
    with errors_named(source):
        return _parse_design(data, source)


def _parse_design(data: dict[str, Any], source: str) -> Design:
    if not isinstance(data, dict):
        raise ValueError("a design must be a TOML table")
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise ValueError(f"unknown top-level key(s) {unknown}; allowed: {sorted(_TOP)}")
    for k in ("section", "laminate", "beam"):
        if k not in data:
            raise ValueError(f"missing table [{k}]")
    # the discretisation first: a size beyond its limits is refused before any part of the model is built
    analysis, solver = _parse_analysis(data["analysis"]) if "analysis" in data else (None, None)

    materials = dict(MATERIALS)
    user_mats = data.get("materials", {})
    if not isinstance(user_mats, dict):
        raise ValueError("[materials] must hold tables [materials.NAME]")
    for name, table in user_mats.items():
        where = f"materials.{name}"
        check_keys(where, table, _MATERIAL_KEYS)
        materials[name] = orthotropic(**{k: number(where, k, table[k]) for k in _MATERIAL_KEYS})

    sec = data["section"]
    if not isinstance(sec, dict):
        raise ValueError(f"section = {sec!r} must be a table [section] with shape = one of {sorted(_SECTION_KEYS)}")
    if "shape" not in sec:
        raise ValueError("missing key(s) ['shape'] in [section]")
    shape = sec["shape"]
    if not isinstance(shape, str):
        raise ValueError(f"[section] shape = {shape!r} must be a string, one of {sorted(_SECTION_KEYS)}")
    if shape not in _SECTION_KEYS:
        raise ValueError(f"[section] shape = {shape!r} must be one of {sorted(_SECTION_KEYS)}")
    check_keys("section", sec, _SECTION_KEYS[shape], ("theory",))
    if "theory" in sec:
        analysis = _with_theory(analysis, sec["theory"])

    lam = parse_laminate(data["laminate"], materials, _n_walls(sec))

    beam_t = check_keys("beam", data["beam"], _BEAM_KEYS)
    length = positive("beam", "length", beam_t["length"])

    if shape == "box":
        b = box_beam(positive("section", "width", sec["width"]), positive("section", "depth", sec["depth"]), lam, length)
    elif shape == "diamond":
        b = diamond_beam(positive("section", "width", sec["width"]), positive("section", "depth", sec["depth"]), lam, length)
    else:
        pts = sec["points"]
        if not isinstance(pts, list) or not all(isinstance(p, list) and len(p) == 2 for p in pts):
            raise ValueError(f"[section] points = {pts!r} must be a list of [x, y] pairs")
        b = make_beam([[number("section", "points", v) for v in p] for p in pts], lam, length)

    piezo = control = None
    if "piezo" in data or "control" in data:
        try:
            from jaxbeam.design import control_tables as control_design
        except ImportError as err:  # pragma: no cover - depends on installation
            raise ValueError("[piezo]/[control] tables need jaxbeam.design.control_tables, which is not available") from err
        if "piezo" in data:
            piezo = control_design.parse_piezo(data["piezo"], materials)
        if "control" in data:
            control = control_design.parse_control(data["control"])
    return Design(beam=b, raw=data, materials=materials, source=source, piezo=piezo, control=control, analysis=analysis,
                  solver=solver)


def _parse_analysis(table):
    """``[analysis]``: the discretisation and the closed-loop solver (``None`` when the table gives none)."""
    from jaxbeam.control.solver import SOLVER_KEYS, parse_solver
    from jaxbeam.structure.discretisation import parse_analysis

    solver = None
    if isinstance(table, dict):
        solver = parse_solver(table)
        table = {k: v for k, v in table.items() if k not in SOLVER_KEYS}
    return parse_analysis(table), solver


def _with_theory(analysis, theory):
    """The discretisation with ``[section] theory`` set (a default one when there is no ``[analysis]``)."""
    from jaxbeam.structure.discretisation import Discretisation
    from jaxbeam.structure.section import THEORIES

    if not isinstance(theory, str) or theory not in THEORIES:
        raise ValueError(f"[section] theory = {theory!r} must be one of {list(THEORIES)}")
    return (analysis or Discretisation()).replace(theory=theory)


def _n_walls(sec: dict) -> int | None:
    """Walls of the section table: 4 for box and diamond, one per vertex of a polygon (None if malformed)."""
    if sec["shape"] in ("box", "diamond"):
        return 4
    pts = sec.get("points")
    return len(pts) if isinstance(pts, list) else None


def _per_wall(value) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, list) for v in value)


def parse_laminate(table: dict, materials: dict[str, Orthotropic], n_walls: int | None):
    """The ``[laminate]`` table: one CUS laminate, or one laminate per wall.

    CUS (one list): ``angles_deg = [θ1, …, θn]`` (deg, inner to outer), ``ply_thickness`` one value or one
    per ply (m), ``material`` one name. Per wall: ``angles_deg = [[…], [...], …]`` with one list per wall
    (wall i from vertex i to i + 1, 0-based), ``ply_thickness`` one value for every ply, or one entry per wall
    (a value, or a list with one value per ply of that wall), ``material`` one name or one per wall. A
    ``material`` list with a CUS angle list also gives per-wall laminates (same angles, own materials).
    """
    lam_t = check_keys("laminate", table, _LAMINATE_KEYS)
    mat_t = lam_t["material"]

    def material(name, where):
        if not isinstance(name, str) or name not in materials:
            raise ValueError(
                f"[laminate] material{where} = {name!r} is neither a [materials.NAME] table nor built in; "
                f"known: {sorted(materials)}"
            )
        return materials[name]

    ang_t, pt = lam_t["angles_deg"], lam_t["ply_thickness"]
    per_wall = _per_wall(ang_t) or isinstance(mat_t, list)
    if not per_wall:
        angles = numbers("laminate", "angles_deg", ang_t)
        thickness = ([positive("laminate", "ply_thickness", t) for t in numbers("laminate", "ply_thickness", pt)]
                     if isinstance(pt, list)
                     else positive("laminate", "ply_thickness", pt))
        return laminate(angles, thickness, material(mat_t, ""))

    if n_walls is None:
        raise ValueError("[laminate] per-wall lay-ups need a valid [section]")
    if _per_wall(ang_t):
        if len(ang_t) != n_walls:
            raise ValueError(
                f"[laminate] angles_deg has {len(ang_t)} lay-ups for a section of {n_walls} walls; "
                f"give one list (CUS) or one list per wall (wall i from vertex i to i + 1)"
            )
        wall_angles = [numbers("laminate", f"angles_deg[{i}]", a) for i, a in enumerate(ang_t)]
    else:
        wall_angles = [numbers("laminate", "angles_deg", ang_t)] * n_walls
    if isinstance(mat_t, list):
        if len(mat_t) != n_walls:
            raise ValueError(f"[laminate] material has {len(mat_t)} names for a section of {n_walls} walls; give one or one per wall")
        mats = [material(m, f"[{i}]") for i, m in enumerate(mat_t)]
    else:
        mats = [material(mat_t, "")] * n_walls
    if isinstance(pt, list):
        if len(pt) != n_walls:
            raise ValueError(
                f"[laminate] ply_thickness has {len(pt)} entries for a section of {n_walls} walls; with per-wall "
                "lay-ups give one value, or one entry (a value or a list per ply) per wall"
            )
        wall_t = [
            [positive("laminate", f"ply_thickness[{i}]", v) for v in numbers("laminate", f"ply_thickness[{i}]", t)]
            if isinstance(t, list)
            else positive("laminate", f"ply_thickness[{i}]", t)
            for i, t in enumerate(pt)
        ]
    else:
        wall_t = [positive("laminate", "ply_thickness", pt)] * n_walls
    walls = []
    for i, (a, t, m) in enumerate(zip(wall_angles, wall_t, mats)):
        if isinstance(t, list) and len(t) != len(a):
            raise ValueError(f"[laminate] ply_thickness[{i}] has {len(t)} values for the {len(a)} plies of wall {i}")
        walls.append(laminate(a, t, m))
    return tuple(walls)


def load_design(path: str | Path) -> Design:
    """Read and validate a DESIGN.toml file (every ``ValueError`` names it)."""
    return parse_design(read_toml(path), source=str(path))


def example_raw(
    name: str, ply_angle_deg: float, *, n_plies: int = N_PLIES, material: str = "graphite-epoxy-table-3.1",
    piezo: bool = False, piezo_thickness: float | None = None,
) -> dict[str, Any]:
    """The DESIGN.toml dictionary of a built-in example (see :mod:`jaxbeam.cases.examples`): [θ]_n walls of a
    built-in material and, with ``piezo``, the documented default layout
    (:data:`jaxbeam.structure.piezo.DEFAULT_LAYOUTS`; ``piezo_thickness`` overrides every layer's thickness, m)."""
    if name not in EXAMPLES:
        raise ValueError(f"unknown example {name!r}; choose one of {sorted(EXAMPLES)}")
    geo, shape = (BOX, "box") if name == "box-beam" else (DIAMOND, "diamond")
    raw = {
        "section": {"shape": shape, "width": geo["width"], "depth": geo["depth"]},
        "laminate": {
            "material": material,
            "angles_deg": [float(ply_angle_deg)] * n_plies,
            "ply_thickness": geo["thickness"] / n_plies,
        },
        "beam": {"length": geo["length"]},
    }
    if piezo:
        from jaxbeam.structure.piezo import CHANNELS, DEFAULT_LAYOUTS

        spec = DEFAULT_LAYOUTS[name]
        raw["piezo"] = {}
        for ch in CHANNELS:
            layer = {"material": "PZT-4", "position": "outer",
                     "thickness": spec[ch]["thickness"] if piezo_thickness is None else float(piezo_thickness)}
            if spec[ch]["walls"] is not None:
                layer["walls"] = list(spec[ch]["walls"])
            raw["piezo"][ch] = layer
    return raw


def example_design(name: str, ply_angle_deg: float = 0.0) -> Design:
    """A built-in example (``"box-beam"`` or ``"diamond-wing"``) as a :class:`Design`."""
    return parse_design(example_raw(name, ply_angle_deg), source=f"example {name}")
