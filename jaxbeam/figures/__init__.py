"""The thesis's results figures, regenerated from the model (``jaxbeam figures``).

Every results figure of Yildiz (2015) — 3.3, 3.4, 3.5, 3.7, 3.8 (free vibration, chapter 3) and 4.3–4.15
(piezoelectric control, chapter 4) — is one function of :mod:`jaxbeam.figures.chapter3` or
:mod:`jaxbeam.figures.chapter4` that computes its data with the public library API (section properties,
modes, closed-loop gain sweeps, LQR, impulse responses; no physics of its own) and returns a
:class:`~jaxbeam.figures.render.Rendered`: a ``matplotlib.figure.Figure`` and a markdown caption that states
what is plotted, the parameters, how the thesis's ambiguities were resolved and whether the thesis's stated
trend is reproduced, with the numbers.

.. code-block:: python

    from jaxbeam.figures import render
    r = render.build("4.11")            # Rendered(number, title, figure, caption)
    render.generate("figures/", ["4.11", "4.12"])   # PNGs + index.md, written atomically

This module is the registry only: it imports neither JAX nor matplotlib (the command line's ``--help`` and
usage errors stay instant).
"""

from __future__ import annotations

import re

#: figure number → (module, function, short title); the order of ``jaxbeam figures`` and of index.md
FIGURES: dict[str, tuple[str, str, str]] = {
    "3.3": ("chapter3", "fig_3_3", "Stiffness quantities a_ij of the box beam vs ply angle"),
    "3.4": ("chapter3", "fig_3_4", "First two flapwise (vertical) frequencies of the box beam vs ply angle"),
    "3.5": ("chapter3", "fig_3_5", "First two chordwise (lateral) frequencies of the box beam vs ply angle"),
    "3.7": ("chapter3", "fig_3_7", "Stiffness quantities a_ij of the diamond wing vs ply angle"),
    "3.8": ("chapter3", "fig_3_8", "First two flapwise and chordwise frequencies of the diamond wing vs ply angle"),
    "4.3": ("chapter4", "fig_4_3", "Diamond cross-section with its embedded piezo layers"),
    "4.4": ("chapter4", "fig_4_4", "Stiffness quantities a_ij of the adaptive diamond (with piezo plies) vs ply angle"),
    "4.5": ("chapter4", "fig_4_5", "Natural frequencies of the adaptive diamond wing vs ply angle (zero gain)"),
    "4.6": ("chapter4", "fig_4_6", "First natural frequencies vs K_p for selected ply angles"),
    "4.7": ("chapter4", "fig_4_7", "First natural frequencies vs K_p for selected lengths"),
    "4.8": ("chapter4", "fig_4_8", "First natural frequencies vs K_p for selected slenderness ratios"),
    "4.9": ("chapter4", "fig_4_9", "First damped frequencies vs K_v for selected ply angles"),
    "4.10": ("chapter4", "fig_4_10", "First damped frequencies vs K_v for selected lengths"),
    "4.11": ("chapter4", "fig_4_11", "First damping factors vs K_v for selected ply angles"),
    "4.12": ("chapter4", "fig_4_12", "Tip impulse response under the four control laws"),
    "4.13": ("chapter4", "fig_4_13", "Tip impulse response for selected velocity feedback gains"),
    "4.14": ("chapter4", "fig_4_14", "Tip impulse response under LQR control for a grid of alpha, beta"),
    "4.15": ("chapter4", "fig_4_15", "Damping characteristics: LQR from underdamped to overdamped"),
}

#: the registered figure numbers, in order
NUMBERS: tuple[str, ...] = tuple(FIGURES)


def file_name(number: str) -> str:
    """``"4.11"`` → ``"fig_4_11.png"``."""
    return "fig_" + number.replace(".", "_") + ".png"


def parse_number(text: str) -> str:
    """A figure number from ``4.11``, ``4_11``, ``fig_4_11`` or ``fig_4_11.png`` (``ValueError`` naming the
    valid ones when it is not a registered figure)."""
    t = str(text).strip().lower()
    t = re.sub(r"^(fig(ure)?[ _.-]?)", "", t)
    t = re.sub(r"\.png$", "", t).replace("_", ".")
    if t not in FIGURES:
        raise ValueError(f"unknown figure {text!r}; valid figures: {', '.join(NUMBERS)}")
    return t


__all__ = ["FIGURES", "NUMBERS", "file_name", "parse_number"]
