"""The discretisation: which Galerkin model, how many terms per field, how many Gauss points per wall.

One static, hashable value (usable as a ``jit`` static argument and as a cache key) instead of loose
``model``/``n_terms``/``n_gauss`` keywords. A DESIGN.toml may carry it as an ``[analysis]`` table::

    [analysis]
    model = "shearable"     # "shearable" | "unshearable" | "extension-twist" | "full" (docs/theory.md §3)
    n_terms = 10            # Galerkin terms per field
    n_gauss = 2             # Gauss points per wall (2 is exact on straight walls)

The section theory (``[section] theory`` of a DESIGN.toml, ``[model] theory`` of a PROBLEM/SWEEP file,
``--theory`` on the command line) rides along as :attr:`Discretisation.theory`: like the model, it is a static
modelling choice of the whole analysis (docs/theory.md §10).

:func:`dropped_couplings` names the section couplings a model cannot represent (e.g. the bending–twist a37
of a CAS box under ``shearable``, whose unknowns hold no twist), so a caller can warn instead of dropping
them silently.
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np

from jaxbeam.io.toml import check_keys, integer
from jaxbeam.structure.galerkin import MODELS, get_model
from jaxbeam.structure.section import DEFAULT_THEORY, THEORIES, check_theory, section_properties

#: ω1…ω4 of the thesis's beams converge to 1e-5 by 10 terms (docs/theory.md §3).
DEFAULT_N_TERMS = 10
DEFAULT_MODEL = "shearable"
DEFAULT_N_GAUSS = 2
#: sizes beyond which the Galerkin matrices stop being a beam model and start being a memory problem
MAX_N_TERMS = 40
_N_TERMS_WHY = "Galerkin terms per field; beyond it the matrices stop being a beam model and become a memory problem"


@dataclasses.dataclass(frozen=True)
class Discretisation:
    """Static discretisation of the Galerkin model.

    Attributes:
        model: Galerkin model name (:data:`jaxbeam.structure.galerkin.MODELS`).
        n_terms: admissible functions per unknown field (1 … 40).
        n_gauss: Gauss points per wall for the section integrals (≥ 1).
        theory: section theory of the stiffness, :data:`~jaxbeam.structure.section.THEORIES`
            (``"librescu-song"``, the thesis's, or ``"shear-flow"``; docs/theory.md §10).
    """

    model: str = DEFAULT_MODEL
    n_terms: int = DEFAULT_N_TERMS
    n_gauss: int = DEFAULT_N_GAUSS
    theory: str = DEFAULT_THEORY

    def __post_init__(self):
        get_model(self.model)
        check_theory(self.theory)
        for name, lo, hi in (("n_terms", 1, MAX_N_TERMS), ("n_gauss", 1, 16)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                raise ValueError(f"{name}={v!r} must be an integer in [{lo}, {hi}]")

    def replace(self, **changes) -> Discretisation:
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})

    def as_table(self) -> dict:
        """The ``[analysis]`` table of this discretisation (the theory lives in ``[section]``: :attr:`theory`)."""
        return {"model": self.model, "n_terms": int(self.n_terms), "n_gauss": int(self.n_gauss)}


def parse_analysis(table: dict) -> Discretisation:
    """Validate an ``[analysis]`` table (all keys optional)."""
    t = check_keys("analysis", table, (), ("model", "n_terms", "n_gauss"))
    kw = {}
    if "model" in t:
        if t["model"] not in MODELS:
            raise ValueError(f"[analysis] model = {t['model']!r} must be one of {sorted(MODELS)}")
        kw["model"] = t["model"]
    if "n_terms" in t:
        kw["n_terms"] = parse_n_terms("analysis", t["n_terms"])
    if "n_gauss" in t:
        kw["n_gauss"] = integer("analysis", "n_gauss", t["n_gauss"])
    return Discretisation(**kw)


def parse_n_terms(where: str, value) -> int:
    """``n_terms`` of the TOML table ``[where]`` (``[analysis]`` of a DESIGN.toml, ``[model]`` of a PROBLEM or
    SWEEP): an integer in [1, :data:`MAX_N_TERMS`], else ``ValueError`` naming the table, key and value."""
    n = integer(where, "n_terms", value)
    if n > MAX_N_TERMS:
        raise ValueError(f"[{where}] n_terms = {n} exceeds MAX_N_TERMS = {MAX_N_TERMS} ({_N_TERMS_WHY})")
    return n


#: strain indices (a_ij index − 1) each model's unknowns produce
_MODEL_STRAINS = {name: frozenset(s for s, *_ in spec.strains) for name, spec in MODELS.items()}


#: the 7×7 section stiffness, one compilation per pytree structure (eager evaluation costs ~150 small compiles)
section_stiffness = jax.jit(lambda points, walls, theory=DEFAULT_THEORY: section_properties(points, walls,
                                                                                          theory=theory).a,
                            static_argnames=("theory",))


def dropped_couplings(a, model: str, rtol: float = 1e-6) -> list[str]:
    """Stiffness couplings a_ij (i in the model, j not) that ``model`` drops, as ``"a37"`` strings.

    A coupling counts when |a_ij| > rtol·√(a_ii a_jj). ``a``: the 7×7 section stiffness (concrete).
    """
    a = np.asarray(a, np.float64)
    inside = _MODEL_STRAINS[get_model(model).name]
    out = []
    for i in sorted(inside):
        for j in range(7):
            if j in inside:
                continue
            scale = np.sqrt(abs(a[i, i] * a[j, j]))
            if scale > 0 and abs(a[i, j]) > rtol * scale:
                lo, hi = min(i, j), max(i, j)
                out.append(f"a{lo + 1}{hi + 1}")
    return sorted(set(out))


def warn_dropped(beam, model: str, source: str, stacklevel: int = 2, theory: str = DEFAULT_THEORY) -> list[str]:
    """Warn (``UserWarning``) when the default ``"shearable"`` model drops couplings of ``beam``'s section
    (e.g. the bending–twist a37 of a CAS box, or the bending–warping a36 of an unsymmetric polygon); returns
    them. The reduced models (``unshearable``, ``extension-twist``) drop couplings by definition and a chosen
    one is not warned about; ``full`` drops none. Costs one section compilation per pytree structure."""
    import warnings

    if model != DEFAULT_MODEL:
        return []
    dropped = dropped_couplings(section_stiffness(beam.points, beam.walls, theory=theory), model)
    if dropped:
        warnings.warn(
            f"{source}: the {model!r} model drops the section coupling(s) {', '.join(dropped)} of this lay-up; "
            f'use model = "full" to keep them', UserWarning, stacklevel=stacklevel + 1,
        )
    return dropped


__all__ = ["warn_dropped", "Discretisation", "parse_analysis", "parse_n_terms", "dropped_couplings", "DEFAULT_N_TERMS",
           "DEFAULT_MODEL", "MAX_N_TERMS", "THEORIES", "DEFAULT_THEORY"]
