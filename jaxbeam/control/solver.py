"""Which closed-loop solver evaluates a design: the full 2N-state reference or the reduced model.

``[analysis]`` of a DESIGN.toml may name it (the optimizer writes it into ``optimum.toml``, so a re-run
evaluates the optimum the same way)::

    [analysis]
    solver = "reduced"        # | "full"
    retained_modes = 8        # reduced only: m, the retained undamped modes (default 8)
    static_orders = 2         # reduced only: p, the static-correction orders (default 2)

The reduced model (:mod:`jaxbeam.control.reduced`) keeps the m lowest undamped modes plus 2p
static-correction vectors (2m + 4p states instead of 2N); its accuracy and its stability limit are stated
in docs/theory.md §8.
"""

from __future__ import annotations

import dataclasses

from jaxbeam.io.toml import check_keys, integer

SOLVERS = ("reduced", "full")
#: the keys of ``[analysis]`` that belong to the solver (the others are the discretisation's)
SOLVER_KEYS = ("solver", "retained_modes", "static_orders")


@dataclasses.dataclass(frozen=True)
class Solver:
    """A closed-loop solver choice (static configuration).

    Attributes:
        name: ``"reduced"`` or ``"full"``.
        retained_modes, static_orders: the reduced model's m and p (``None``: the user of the choice decides,
            e.g. :class:`optimize.model.WingModel` from the modes it reports); not allowed with ``"full"``.
    """

    name: str = "reduced"
    retained_modes: int | None = None
    static_orders: int | None = None

    def __post_init__(self):
        if self.name not in SOLVERS:
            raise ValueError(f"solver = {self.name!r} must be one of {list(SOLVERS)}")
        if self.name == "full" and (self.retained_modes is not None or self.static_orders is not None):
            raise ValueError("retained_modes / static_orders apply to solver = 'reduced' only")
        for k in ("retained_modes", "static_orders"):
            v = getattr(self, k)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ValueError(f"{k} = {v!r} must be an integer >= 1")

    def as_table(self) -> dict:
        """The solver's keys of an ``[analysis]`` table."""
        t = {"solver": self.name}
        t.update({k: int(getattr(self, k)) for k in ("retained_modes", "static_orders") if getattr(self, k) is not None})
        return t


def retained_modes_for(n_keep: int, at_least: int | None = None) -> int:
    """The reduced model's default m for ``n_keep`` reported modes: 4 modes beyond them, rounded up to even
    (the diamond's double pairs stay together), at least ``at_least`` (default
    :data:`jaxbeam.control.reduced.DEFAULT_N_MODES`, 8). The error grows towards the truncation: at n_terms 8
    the 5th and 6th of 6 reported modes are within 2e-8 of the full damping with m = 10, the first four within 2e-11."""
    from jaxbeam.control.reduced import DEFAULT_N_MODES

    return max(DEFAULT_N_MODES if at_least is None else at_least, 2 * ((n_keep + 5) // 2))


def parse_solver(table: dict) -> Solver | None:
    """The solver keys of an ``[analysis]`` table (``None`` when it names none)."""
    t = {k: v for k, v in table.items() if k in SOLVER_KEYS}
    if not t:
        return None
    check_keys("analysis", t, (), SOLVER_KEYS)
    if "solver" not in t:
        raise ValueError("[analysis] retained_modes / static_orders need solver = 'reduced'")
    kw = {k: integer("analysis", k, t[k]) for k in ("retained_modes", "static_orders") if k in t}
    return Solver(t["solver"], **kw)


__all__ = ["SOLVERS", "SOLVER_KEYS", "Solver", "parse_solver", "retained_modes_for"]
