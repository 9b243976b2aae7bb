"""``jaxbeam figures``: the registry is the thesis's list of results figures, every written figure has finite
data on every axes (checked on the ``Figure`` objects), index.md has a caption per PNG, and bad arguments are
one-line usage errors (exit 2) answered before any model is built. The full set runs under ``-m slow``."""

import os
import re
from pathlib import Path

import numpy as np
import pytest

from jaxbeam.cli.main import main
from jaxbeam.figures import FIGURES, NUMBERS, file_name, parse_number

#: the thesis's results figures (issue 15)
THESIS_FIGURES = {"3.3", "3.4", "3.5", "3.7", "3.8", "4.3", "4.4", "4.5", "4.6", "4.7", "4.8", "4.9", "4.10", "4.11",
                  "4.12", "4.13", "4.14", "4.15"}


def _finite(values) -> bool:
    a = np.asarray(values, dtype=float)
    return a.size > 0 and bool(np.isfinite(a).any())


def _axes_has_data(ax) -> bool:
    for line in ax.lines:
        if _finite(line.get_xydata()):
            return True
    for c in ax.collections:
        if _finite(c.get_offsets()) and np.asarray(c.get_offsets()).size > 0 and c.get_paths() == []:
            return True
        if any(_finite(p.vertices) for p in c.get_paths()):
            return True
    for im in ax.images:
        if _finite(im.get_array()):
            return True
    return False


def check_rendered(r) -> None:
    axes = r.figure.axes
    assert axes, f"Fig {r.number} has no axes"
    empty = [i for i, ax in enumerate(axes) if not _axes_has_data(ax)]
    assert not empty, f"Fig {r.number}: axes {empty} have no finite data"
    for ax in axes:
        assert ax.get_xlabel() or ax.get_ylabel() or ax.get_title(), f"Fig {r.number}: an axes without any label"
    assert any(ax.get_xlabel() for ax in axes) and any(ax.get_ylabel() for ax in axes), f"Fig {r.number}: no axis label"
    assert len(r.caption) > 200, f"Fig {r.number}: caption too short"


def check_index(out: str, numbers) -> None:
    with open(os.path.join(out, "index.md"), encoding="utf-8") as f:
        text = f.read()
    pngs = sorted(n for n in os.listdir(out) if n.endswith(".png"))
    assert pngs == sorted(file_name(n) for n in numbers)
    for png in pngs:
        m = re.search(r"!\[[^\]]*\]\(" + re.escape(png) + r"\)\n\n(?P<caption>[^\n]+)\n", text)
        assert m, f"index.md has no entry for {png}"
        assert len(m.group("caption")) > 200, f"index.md's caption for {png} is too short"


def test_registered_figures_are_the_thesis_results_figures():
    assert set(NUMBERS) == THESIS_FIGURES
    assert list(FIGURES) == list(NUMBERS)
    assert file_name("4.11") == "fig_4_11.png"
    assert parse_number("fig_4_11.png") == parse_number("4_11") == "4.11"


def test_unknown_only_is_a_usage_error_naming_it(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["figures", "--out", str(tmp_path), "--only", "4.3", "4.99"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "4.99" in err and "3.3" in err and "4.15" in err and len(err.strip().splitlines()) == 1
    assert not os.listdir(tmp_path)


def test_unwritable_out_is_one_line_exit_2(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    assert main(["figures", "--out", str(blocker / "sub"), "--only", "4.3"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("jaxbeam: error: --out") and len(err.strip().splitlines()) == 1
    assert main(["figures", "--out", str(blocker), "--only", "4.3", "--quiet"]) == 2


def test_cheap_figure_is_written_with_data_and_caption(tmp_path):
    from jaxbeam.figures.render import generate

    seen = []
    written = generate(str(tmp_path), ["4.3"], quiet=True, on_figure=seen.append)
    assert [os.path.basename(p) for p in written] == ["fig_4_3.png", "index.md"]
    assert [r.number for r in seen] == ["4.3"]
    check_rendered(seen[0])
    check_index(str(tmp_path), ["4.3"])
    assert not [n for n in os.listdir(tmp_path) if n.startswith(".")], "a temporary file was left behind"


@pytest.mark.slow  # every figure (~1-3 min on one core, compiling)
def test_every_figure_has_data_and_a_caption(tmp_path):
    import importlib

    from jaxbeam.figures.render import generate

    for n, (module, func, _) in FIGURES.items():
        assert callable(getattr(importlib.import_module(f"jaxbeam.figures.{module}"), func)), n
    seen = []
    generate(str(tmp_path), None, quiet=True, on_figure=seen.append)
    assert [r.number for r in seen] == list(NUMBERS)
    for r in seen:
        check_rendered(r)
    check_index(str(tmp_path), NUMBERS)


def test_committed_gallery_matches_the_committed_captions():
    """docs/gallery.md is `jaxbeam figures --gallery`'s page of docs/figures/index.md (no stale caption)."""
    from jaxbeam.figures import NUMBERS
    from jaxbeam.figures.render import gallery_markdown

    root = Path(__file__).resolve().parents[1]
    figures, gallery = root / "docs" / "figures", root / "docs" / "gallery.md"
    assert gallery.read_text(encoding="utf-8") == gallery_markdown(str(figures), str(gallery))
    for n in NUMBERS:
        assert (figures / f"fig_{n.replace('.', '_')}.png").stat().st_size > 10_000


def test_json_lists_the_written_figures_and_the_gallery_links_them(tmp_path, capsys):
    import json

    from jaxbeam.cli import main

    gallery = tmp_path / "docs" / "gallery.md"
    assert main(["figures", "--out", str(tmp_path / "figs"), "--only", "4.3", "--json", "--gallery", str(gallery)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [f["number"] for f in out["figures"]] == ["4.3"] and out["figures"][0]["caption"]
    assert "](../figs/fig_4_3.png)" in gallery.read_text(encoding="utf-8")
