"""Atomic file writers: a file holds its previous content or all of the new one, never a part, whatever happens while
it is written (a full disk, a killed process, Ctrl-C).

Each writer writes to a temporary file in the target's folder (``.NAME.XXXX.tmp``), ``fsync``s it, gives it the
permission bits a plain ``open(path, "w")`` would, and ``os.replace``s it over the target; on any exception the
temporary file is removed and the exception re-raised. Every file jaxbeam writes goes through here (reports, CSVs,
plots, state-space NPZ files, figures); :mod:`optimize.outputs` builds its output folders on them.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

_UMASK: list[int] = []


def _new_file_mode(path: Path) -> int:
    """The permission bits a plain ``open(path, "w")`` would give: those of the file it replaces, or 0o666
    less the umask (``mkstemp`` makes 0o600 files)."""
    with contextlib.suppress(OSError):
        return os.stat(path).st_mode & 0o7777
    if not _UMASK:
        mask = os.umask(0o022)
        os.umask(mask)
        _UMASK.append(mask)
    return 0o666 & ~_UMASK[0]


def _atomic_write(path: str | os.PathLike, write: Callable[[IO[bytes]], None]) -> Path:
    """Write ``path`` through ``write(file)`` on a temporary file in the same folder, ``fsync`` it and rename
    it over ``path``; on any exception the temporary file is removed and the exception re-raised."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=f".tmp{path.suffix}")
    try:
        try:
            f = os.fdopen(fd, "wb")
        except BaseException:
            os.close(fd)
            raise
        with f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _new_file_mode(path))
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically: the file holds its previous content or all of ``data``, never a
    part (temporary file in the same folder, ``fsync``, ``os.replace``). Returns the path."""
    return _atomic_write(path, lambda f: f.write(data))


def atomic_write_text(path: str | os.PathLike, text: str, *, encoding: str = "utf-8") -> Path:
    """:func:`atomic_write_bytes` of ``text`` encoded with ``encoding``; newlines are written as given."""
    return atomic_write_bytes(path, text.encode(encoding))


def _non_finite(obj: Any, where: str = "") -> tuple[str, float] | None:
    """The first NaN or infinity in a JSON-like value, as (key path like ``["a"][2]``, value), or None."""
    if isinstance(obj, float):
        return None if math.isfinite(obj) else (where or "the value", obj)
    if isinstance(obj, dict):
        items = ((f"{where}[{k!r}]", v) for k, v in obj.items())
    elif isinstance(obj, list | tuple):
        items = ((f"{where}[{i}]", v) for i, v in enumerate(obj))
    else:
        return None
    for key, value in items:
        found = _non_finite(value, key)
        if found:
            return found
    return None


def atomic_write_json(path: str | os.PathLike, obj: Any, *, indent: int | None = 2) -> Path:
    """Write ``obj`` as strict JSON (``allow_nan=False``, a final newline) with :func:`atomic_write_bytes`.

    Raises ``ValueError`` naming the key path of a NaN or infinity (JSON has none; here one is a programming
    error: a missing value is ``None``) before anything is written."""
    try:
        text = json.dumps(obj, allow_nan=False, indent=indent)
    except ValueError:
        found = _non_finite(obj)
        if found is None:
            raise
        raise ValueError(f"cannot write {path} as JSON: {found[0]} is {found[1]!r} (JSON has no NaN or "
                         "infinity; write None for a missing value)") from None
    return atomic_write_text(path, text + "\n")


def atomic_savefig(fig: Any, path: str | os.PathLike, **kw: Any) -> Path:
    """``fig.savefig`` (a matplotlib Figure) to ``path`` atomically, like :func:`atomic_write_bytes`. The format
    is ``kw["format"]``, else the suffix of ``path``, else matplotlib's ``savefig.format``; ``kw`` goes to
    ``savefig``."""
    fmt = kw.pop("format", None) or Path(path).suffix.lstrip(".")
    if not fmt:
        import matplotlib

        fmt = matplotlib.rcParams["savefig.format"]
    return _atomic_write(path, lambda f: fig.savefig(f, format=fmt, **kw))


def atomic_write_npz(path: str | os.PathLike, **arrays) -> Path:
    """``numpy.savez`` of ``arrays`` to ``path`` exactly (no suffix added), atomically."""
    import numpy as np

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return atomic_write_bytes(path, buf.getvalue())


__all__ = ["atomic_write_bytes", "atomic_write_text", "atomic_write_json", "atomic_savefig", "atomic_write_npz"]
