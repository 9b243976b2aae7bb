"""What produced a result: versions, the command or function, the discretisation and a UTC timestamp.

Every JSON output of the command line (and the sweep metadata and optimizer reports) carries one
:func:`provenance` object, so a number found in a file later can be traced and reproduced.
"""

from __future__ import annotations

import datetime
import sys
from importlib import metadata


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:  # pragma: no cover - source checkout without metadata
        return "unknown"


def provenance(produced_by: str, *, model: str | None = None, n_terms: int | None = None, **extra) -> dict:
    """``{"produced_by", "model", "n_terms", "versions": {jaxbeam, jax, jaxlib, python}, "timestamp", …}``."""
    out = {"produced_by": produced_by}
    if model is not None:
        out["model"] = model
    if n_terms is not None:
        out["n_terms"] = int(n_terms)
    out.update(extra)
    out["versions"] = {
        "jaxbeam": _version("jaxbeam"), "jax": _version("jax"), "jaxlib": _version("jaxlib"),
        "python": sys.version.split()[0],
    }
    out["timestamp"] = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    return out


__all__ = ["provenance"]
