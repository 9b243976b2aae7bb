"""Every README example runs: the Python blocks (in order, one namespace) and the `jaxbeam …` command lines.

Both start many compilations and worker processes, so they are marked slow (CI runs them after the default
suite). Commands run in-process (``jaxbeam.cli.main``) in a scratch folder holding a copy of ``examples/``, so
nothing is written into the checkout. The README's cluster commands (an `sh` block: `dask scheduler`, `dask worker`,
`jaxbeam sweep --scheduler`) need a cluster; tests/test_dask_sweeps.py runs exactly that sequence on localhost.
"""

import re
import shlex
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()



def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, re.S)


def _commands() -> list[str]:
    out = []
    for block in _blocks("bash"):
        for line in block.splitlines():
            cmd = line.split("#")[0].strip()
            if cmd.startswith("jaxbeam ") and "[" not in cmd and cmd != "jaxbeam optimize":
                out.append(cmd)
    return out


def test_readme_lists_commands_and_python():
    assert len(_commands()) >= 15
    assert len(_blocks("python")) >= 4


@pytest.mark.slow
def test_readme_command_lines_run(tmp_path, monkeypatch, capsys):
    from jaxbeam.cli import main

    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    for cmd in _commands():
        rc = main(shlex.split(cmd)[1:])
        err = capsys.readouterr().err
        # `optimize` exits 1 when the optimum is not a success: still a run; anything else must be 0
        assert rc == 0 or (cmd.startswith("jaxbeam optimize") and rc == 1), f"{cmd!r} exited {rc}: {err}"


#: optional extras a README block may import; the block is skipped (not failed) where the extra is absent
_EXTRAS = {"control": "python-control", "openmdao": "OpenMDAO"}


@pytest.mark.slow
@pytest.mark.parametrize("k", range(len(_blocks("python"))), ids=lambda k: f"block{k + 1}")
def test_readme_python_block_runs_on_its_own(k, monkeypatch, capsys):
    """Each block runs in a fresh namespace (a reader copies one block, not the page) and prints something."""
    import importlib.util

    block = _blocks("python")[k]
    for module, name in _EXTRAS.items():
        if re.search(rf"^\s*import {module}\b|^\s*from {module}\b", block, re.M) and importlib.util.find_spec(module) is None:
            pytest.skip(f"README python block {k + 1} needs {name} (pip install 'jaxbeam[{module}]')")
    monkeypatch.chdir(ROOT)
    exec(compile(block, f"README.md python block {k + 1}", "exec"), {"__name__": "__main__"})
    assert capsys.readouterr().out.strip(), f"README python block {k + 1} prints nothing"
