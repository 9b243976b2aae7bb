"""The ``[piezo]`` and ``[control]`` tables of DESIGN.toml: validated parsing into layout and settings.

``[piezo]`` (all lengths in m)::

    [piezo]
    sensor_hoop = false        # optional: hoop strain in the sensor charge (default: eq 4.23 as printed)

    [piezo.flap]               # channel "flap" (electrodes sign(y), tip rotation θx) and/or [piezo.chord];
                               # or [piezo.both]: one ply whose per-wall electrodes serve both channels
                               # (every covered wall must have one sign of x and of y, e.g. the diamond)
    material = "PZT-4"         # built-in "PZT-4", "PZT-5H", or a name defined under [piezo.materials]
    thickness = 0.5e-3         # layer thickness, m (> 0, at most the host wall thickness)
    position = "outer"         # "outer", "inner" or a host ply index (0 = before the first, inner ply)
    walls = [0, 1, 2, 3]       # optional: covered walls (wall i from vertex i to i + 1); default all

    [piezo.materials.MY-PZT]   # optional custom piezo material, either full constants (SI) ...
    c11 = 139e9                #   c11, c12, c13, c33, c44 (Pa), e31, e33 (C/m^2), eps33S (F/m), rho (kg/m^3)
    ...
    # ... or reduced ones on an elastic material of the design's [materials]:
    # elastic = "name", e31_bar = -14.96, eps33_bar = 7.6e-9

``[control]``::

    [control]
    kp = 0.0                   # proportional gain K_p, dimensionless (V/V): one value or [flap, chord]
    kv = 0.0                   # velocity gain K_v, s (>= 0): one value or [flap, chord]
    n_terms = 10               # Galerkin terms per field (default: [analysis], else 10)
    n_modes = 6                # modes reported
    [control.lqr]              # LQR weights (sec. 4.5): Z = diag(alpha K, beta M), R = eta F^T K^-1 F
    alpha = 1.0
    beta = 1.0
    eta = 1.0

Unknown or missing keys raise ``ValueError`` naming the key.
"""

from __future__ import annotations

import dataclasses

from jaxbeam._validation import require_int_at_least
from jaxbeam.control.closed_loop import Gains, gains
from jaxbeam.control.lqr import LQRWeights, lqr_weights
from jaxbeam.io.toml import check_keys, number
from jaxbeam.structure.discretisation import DEFAULT_N_TERMS, parse_n_terms
from jaxbeam.structure.materials import Orthotropic
from jaxbeam.structure.piezo import (
    BOTH,
    CHANNELS,
    PIEZO_MATERIALS,
    PiezoLayout,
    PiezoMaterial,
    piezo_layer,
    piezo_layout,
    piezo_material,
    piezo_material_reduced,
)

_PIEZO_KEYS = {"sensor_hoop", "materials", *CHANNELS, BOTH}
_LAYER_KEYS = {"material", "thickness", "position", "walls"}
_FULL_KEYS = {"c11", "c12", "c13", "c33", "c44", "e31", "e33", "eps33S", "rho"}
_REDUCED_KEYS = {"elastic", "e31_bar", "eps33_bar"}
_CONTROL_KEYS = {"kp", "kv", "n_terms", "n_modes", "lqr"}
_LQR_KEYS = {"alpha", "beta", "eta"}


def _piezo_materials(table: dict, materials: dict[str, Orthotropic]) -> dict[str, PiezoMaterial]:
    out = dict(PIEZO_MATERIALS)
    for name, spec in table.items():
        where = f"piezo.materials.{name}"
        if not isinstance(spec, dict):
            raise ValueError(f"[{where}] must be a table")
        if "elastic" in spec:
            check_keys(where, spec, tuple(sorted(_REDUCED_KEYS)))
            el = spec["elastic"]
            if el not in materials:
                raise ValueError(f"[{where}] elastic={el!r} is not a known material; known: {sorted(materials)}")
            out[name] = piezo_material_reduced(
                elastic=materials[el], e31_bar=number(where, "e31_bar", spec["e31_bar"]),
                eps33_bar=number(where, "eps33_bar", spec["eps33_bar"]),
            )
        else:
            check_keys(where, spec, tuple(sorted(_FULL_KEYS)))
            out[name] = piezo_material(**{k: number(where, k, v) for k, v in spec.items()})
    return out


def parse_piezo(table: dict, materials: dict[str, Orthotropic]) -> PiezoLayout:
    """Validate a ``[piezo]`` table and build the :class:`~jaxbeam.structure.piezo.PiezoLayout`.

    ``materials`` maps the design's elastic material names (for custom piezo materials given by reduced
    constants). The layout is checked against a beam later (:func:`jaxbeam.control.closed_loop.check_design`).
    """
    check_keys("piezo", table, (), tuple(sorted(_PIEZO_KEYS)))
    channels = [c for c in (*CHANNELS, BOTH) if c in table]
    if not channels:
        raise ValueError(f"missing key(s): [piezo] needs at least one channel table of {[*CHANNELS, BOTH]}")
    if BOTH in table and any(c in table for c in CHANNELS):
        raise ValueError(f"[piezo.{BOTH}] serves both channels: it cannot be combined with [piezo.flap] or [piezo.chord]")
    pm = _piezo_materials(table.get("materials", {}), materials)
    layers = []
    for ch in channels:
        where = f"piezo.{ch}"
        spec = table[ch]
        check_keys(where, spec, ("thickness",), tuple(sorted(_LAYER_KEYS - {"thickness"})))
        mat = spec.get("material", "PZT-4")
        if mat not in pm:
            raise ValueError(f"[{where}] unknown piezo material {mat!r}; known: {sorted(pm)}")
        pos = spec.get("position", "outer")
        walls = spec.get("walls")
        if walls is not None and (
            not isinstance(walls, list) or not all(isinstance(w, int) and not isinstance(w, bool) for w in walls)
        ):
            raise ValueError(f"[{where}] walls={walls!r} must be a list of wall indices")
        layers.append(piezo_layer(ch, number(where, "thickness", spec["thickness"]), pm[mat], pos, walls))
    hoop = table.get("sensor_hoop", False)
    if not isinstance(hoop, bool):
        raise ValueError(f"[piezo] sensor_hoop={hoop!r} must be true or false")
    return piezo_layout(layers, sensor_hoop=hoop)


@dataclasses.dataclass(frozen=True)
class ControlSettings:
    """Parsed ``[control]``: gains, LQR weights and the discretisation."""

    gains: Gains
    lqr: LQRWeights
    n_terms: int = DEFAULT_N_TERMS
    n_modes: int = 6


def _gain(where: str, key: str, v):
    if isinstance(v, list):
        if len(v) != len(CHANNELS):
            raise ValueError(f"[{where}] {key}={v!r} must be one value or one per channel {list(CHANNELS)}")
        return [number(where, key, x) for x in v]
    return number(where, key, v)


def parse_control(table: dict) -> ControlSettings:
    """Validate a ``[control]`` table (see the module docstring) into :class:`ControlSettings`."""
    check_keys("control", table, (), tuple(sorted(_CONTROL_KEYS)))
    g = gains(_gain("control", "kp", table.get("kp", 0.0)), _gain("control", "kv", table.get("kv", 0.0)))
    lq = table.get("lqr", {})
    check_keys("control.lqr", lq, (), tuple(sorted(_LQR_KEYS)))
    w = lqr_weights(**{k: number("control.lqr", k, v) for k, v in lq.items()})
    n_terms = parse_n_terms("control", table.get("n_terms", DEFAULT_N_TERMS))
    n_modes = require_int_at_least("n_modes", table.get("n_modes", 6), 1)
    return ControlSettings(gains=g, lqr=w, n_terms=n_terms, n_modes=n_modes)


__all__ = ["parse_piezo", "parse_control", "ControlSettings"]
