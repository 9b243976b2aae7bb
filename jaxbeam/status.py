r"""One status per design: ``ok``, ``unstable`` or ``invalid`` — never a number that hides a failure.

* ``invalid`` (2): the design is outside the physical domain (:mod:`jaxbeam.structure.domain`), or its
  eigenproblem is beyond float64 resolution (:func:`jaxbeam.linalg.resolved`), or an eigenvalue came out
  non-finite. Its outputs are NaN (``max_real_part`` too: never −inf or a finite stand-in) and the
  ``invalid_reason`` bits say why (:data:`REASONS`).
* ``unstable`` (1): a finite, resolved closed loop with max Re λ > 1e-9 · max |λ| (divergence or flutter-like
  growth; the tolerance absorbs the round-off of the eigensolver).
* ``ok`` (0): everything else. ``stable`` means ``status == ok``.

Codes are small integers so they travel through ``jit``/``vmap`` and NPZ/Zarr files; :func:`names` turns
them into text for CSV and messages, :func:`summary` into the one-line report the CLI prints.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from jaxbeam.structure import domain

OK, UNSTABLE, INVALID = 0, 1, 2
NAMES = ("ok", "unstable", "invalid")

#: invalid_reason bits beyond the domain's (:data:`jaxbeam.structure.domain.CHECKS`, bits 0–6)
UNRESOLVED = 1 << 8
NON_FINITE = 1 << 9

#: bit → text, for every reason a design can be invalid
REASONS = {**domain.CHECKS,
           UNRESOLVED: "eigenproblem beyond float64 resolution (omega_N^2/omega_1^2 > jaxbeam.linalg.SPREAD_LIMIT)",
           NON_FINITE: "non-finite eigenvalue"}

#: relative tolerance of the stability decision: unstable when max Re λ > STABILITY_RTOL · max |λ|
STABILITY_RTOL = 1e-9


def classify(max_real_part, scale, reason) -> jnp.ndarray:
    """Status codes from max Re λ (1/s), the spectrum's scale max |λ| (rad/s) and the invalid-reason bits
    (0 = valid); traceable, any matching batch shape."""
    unstable = max_real_part > STABILITY_RTOL * scale
    return jnp.where(reason != 0, INVALID, jnp.where(unstable, UNSTABLE, OK)).astype(jnp.int32)


def names(status) -> np.ndarray:
    """``"ok"``/``"unstable"``/``"invalid"`` for an array of status codes (numpy)."""
    return np.asarray(NAMES, dtype=object)[np.asarray(status, dtype=int)]


def reasons(bits) -> list[str]:
    """The reasons named by one design's invalid-reason bits."""
    b = int(bits)
    return [text for bit, text in REASONS.items() if b & bit]


class StatusWarning(UserWarning):
    """Some evaluated designs are unstable or invalid (the command line prints it as one warning line)."""


def warn(status, reason=None, what: str = "designs", detail: str = "") -> bool:
    """Issue one :class:`StatusWarning` with :func:`summary` when any design is unstable or invalid; returns
    whether it warned. ``detail`` is appended (e.g. the unstable gain ranges)."""
    c = counts(status)
    if not (c["unstable"] or c["invalid"]):
        return False
    import warnings

    warnings.warn(summary(status, reason, what) + (f"; {detail}" if detail else ""), StatusWarning, stacklevel=2)
    return True


def runs(mask) -> list[tuple[int, int]]:
    """(first, last) index of each run of consecutive True values in a 1-D mask (e.g. the unstable points of a
    sweep)."""
    out, start = [], None
    for k, b in enumerate(np.asarray(mask, bool)):
        if b and start is None:
            start = k
        if start is not None and (not b or k == len(mask) - 1):
            out.append((start, k if b else k - 1))
            start = None
    return out


def counts(status) -> dict[str, int]:
    s = np.asarray(status, dtype=int).ravel()
    return {name: int(np.sum(s == code)) for code, name in enumerate(NAMES)}


def summary(status, reason=None, what: str = "designs") -> str:
    """One line: ``"40 designs: 7 ok, 0 unstable, 33 invalid (33 piezo layer not positive or thicker than its host
    wall)"``; the reasons (with counts) only when some design is invalid and ``reason`` is given."""
    c = counts(status)
    n = sum(c.values())
    line = f"{n} {what}: {c['ok']} ok, {c['unstable']} unstable, {c['invalid']} invalid"
    if reason is not None and c["invalid"]:
        bits = np.asarray(reason, dtype=np.int64).ravel()
        parts = [f"{int(np.sum((bits & bit) != 0))} {text}" for bit, text in REASONS.items() if np.any(bits & bit)]
        line += " (" + "; ".join(parts) + ")"
    return line


__all__ = ["OK", "UNSTABLE", "INVALID", "NAMES", "REASONS", "UNRESOLVED", "NON_FINITE", "STABILITY_RTOL",
           "classify", "names", "reasons", "runs", "counts", "summary", "warn", "StatusWarning"]
