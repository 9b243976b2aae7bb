"""Strict reading of TOML tables shared by DESIGN.toml, PROBLEM.toml and SWEEP.toml: every unknown or
missing key, and every value of the wrong type, is a ``ValueError`` naming the table, key and value."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any


def check_keys(where: str, table: Any, required=(), optional=()) -> dict:
    """``table`` must be a dict holding every ``required`` key and nothing outside required ∪ optional."""
    if not isinstance(table, dict):
        raise ValueError(f"[{where}] must be a table, got {type(table).__name__}")
    unknown = sorted(set(table) - set(required) - set(optional))
    if unknown:
        raise ValueError(f"unknown key(s) {unknown} in [{where}]; allowed: {sorted(set(required) | set(optional))}")
    missing = [k for k in required if k not in table]
    if missing:
        raise ValueError(f"missing key(s) {missing} in [{where}]")
    return table


def number(where: str, key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"[{where}] {key} = {value!r} must be a number")
    return float(value)


def positive(where: str, key: str, value, unit: str = "m") -> float:
    """A number > 0 (a length, width, depth or thickness, in ``unit``), else ``ValueError`` naming the table,
    key and value."""
    v = number(where, key, value)
    if not v > 0 or v == float("inf"):
        raise ValueError(f"[{where}] {key} = {value!r} {unit} must be > 0 and finite")
    return v


def numbers(where: str, key: str, value) -> list[float]:
    if not isinstance(value, list) or not value:
        raise ValueError(f"[{where}] {key} = {value!r} must be a non-empty list of numbers")
    return [number(where, key, v) for v in value]


def integer(where: str, key: str, value, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"[{where}] {key} = {value!r} must be an integer >= {minimum}")
    return value


def read_toml(path) -> dict:
    """Parse a TOML file; unreadable, binary (non-UTF-8) files and syntax errors become ``ValueError`` naming
    the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ValueError(f"cannot read {str(path)!r}: {err.strerror}") from err
    except UnicodeDecodeError as err:
        raise ValueError(f"{path}: not a UTF-8 text file (byte {err.object[err.start]:#04x} at offset "
                         f"{err.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{path}: invalid TOML: {err}") from err
