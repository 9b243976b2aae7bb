"""Start-up: what ``import jaxbeam`` and the command line set up, and that they answer without importing JAX
(jaxbeam/_config.py, jaxbeam/__init__.py, jaxbeam/cli/main.py; docs/theory.md §8)."""

import argparse
import os
import subprocess
import sys
import textwrap

import pytest

from jaxbeam import _config
from jaxbeam.cli.main import Number, Parser, build_parser, main

#: variables the start-up reads; every fresh interpreter here starts without them unless a test sets them
_OURS = ("PJRT_NPROC", "JAX_ENABLE_X64", "JAX_COMPILATION_CACHE_DIR", "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS",
         "JAX_ENABLE_COMPILATION_CACHE", "JAXBEAM_CACHE_DIR", "JAXBEAM_NO_CACHE", "XDG_CACHE_HOME",
         *_config.BLAS_THREAD_VARS, "GOTO_NUM_THREADS")


def _python(code: str, env: dict[str, str] | None = None, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter whose environment has none of :data:`_OURS` but ``env``."""
    full = {k: v for k, v in os.environ.items() if k not in _OURS}
    full.update(env or {})
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=full, capture_output=True, text=True,
                          timeout=timeout)


def _cli(argv: list[str], env: dict[str, str] | None = None) -> dict:
    """Run ``jaxbeam ARGV`` in a fresh interpreter: exit code, output and whether JAX got imported."""
    code = f"""
        import json, sys
        from jaxbeam.cli import main
        try:
            rc = main({argv!r})
        except SystemExit as e:
            rc = e.code
        print(json.dumps({{"rc": rc, "jax": "jax" in sys.modules, "jaxlib": "jaxlib" in sys.modules}}))
        """
    proc = _python(code, env)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout.strip().splitlines()
    import json

    return {**json.loads(out[-1]), "out": "\n".join(out[:-1]), "err": proc.stderr}


# --- the command line answers without JAX ----------------------------------------------------------------


def test_help_does_not_import_jax():
    r = _cli(["--help"])
    assert r["rc"] == 0 and "closed-loop" in r["out"] and "optimize" in r["out"]
    assert not r["jax"] and not r["jaxlib"]


def test_version_names_jaxbeam_jax_jaxlib_and_pjrt_nproc_without_jax():
    from importlib import metadata

    r = _cli(["--version"], {"PJRT_NPROC": "1"})
    assert r["rc"] == 0 and not r["jax"]
    first = r["out"].splitlines()[0]
    assert first.startswith(f"jaxbeam {metadata.version('jaxbeam')} ")
    assert f"jax {metadata.version('jax')}" in first and f"jaxlib {metadata.version('jaxlib')}" in first
    assert "PJRT_NPROC: 1" in r["out"] and "compilation cache:" in r["out"]


USAGE_ERRORS = [
    (["closed-loop", "--example", "diamond-wing", "--kv", "-1"], "--kv=-1.0 s must be non-negative"),
    (["gain-sweep", "--example", "diamond-wing", "--gain", "kv", "--range", "-1e-3", "1", "--out", "x.png"],
     "K_v must be >= 0 s"),
    (["gain-sweep", "--example", "box-beam", "--gain", "kp", "--range", "0", "1", "--points", "1", "--out", "x.png"],
     "--points=1 must be >= 2"),
    (["response", "--example", "box-beam", "--t-end", "-2e-1", "--out", "x.png"], "--t-end=-0.2 s must be positive"),
    (["modes", "--example", "box-beam", "--count", "0"], "--count=0 must be >= 1"),
    (["modes", "--example", "box-beam", "--n-terms", "0"], "--n-terms=0 must be >= 1"),
    (["modes", "--example", "box-beam", "--n-terms", "2.5"], "'2.5' is not an integer"),
    (["closed-loop", "--example", "box-beam", "--kp", "nan"], "'nan' is not a finite number"),
    (["timoshenko", "--modes", "0"], "--modes=0 must be >= 1"),
    (["optimize", "--workers", "0"], "--workers=0 must be >= 1"),
    (["sensitivity", "--example", "box-beam", "--modes", "-1"], "--modes=-1 must be >= 1"),
    (["modes", "--example", "wing"], "invalid choice: 'wing'"),
    (["modes"], "either a DESIGN.toml"),
    (["modes", "/nonexistent/design.toml"], "cannot read '/nonexistent/design.toml'"),
    (["closed-loop", "/nonexistent/design.toml"], "cannot read '/nonexistent/design.toml'"),
]


def test_usage_and_file_errors_exit_2_without_jax(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[section\nshape = 'box'\n")
    cases = [*USAGE_ERRORS, (["modes", str(bad)], "invalid TOML")]
    code = f"""
        import contextlib, io, json, sys
        from jaxbeam.cli import main
        out = []
        for argv, _ in {cases!r}:
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                try:
                    rc = main(argv)
                except SystemExit as e:
                    rc = e.code
            out.append([rc, err.getvalue()])
        print(json.dumps({{"results": out, "jax": "jax" in sys.modules}}))
        """
    proc = _python(code)
    assert proc.returncode == 0, proc.stderr
    import json

    res = json.loads(proc.stdout.strip().splitlines()[-1])
    for (argv, message), (rc, err) in zip(cases, res["results"]):
        assert rc == 2 and message in err, (argv, rc, err)
    assert not res["jax"], "a usage error imported JAX"


def test_kv_negative_is_refused_before_the_model_is_built(capsys):
    assert main(["closed-loop", "--example", "diamond-wing", "--kv", "-1e-3"]) == 2
    err = capsys.readouterr().err
    assert "--kv=-0.001 s must be non-negative" in err and "negative damping" in err


# --- negative numbers are option values ----------------------------------------------------------------


def test_plain_argparse_misreads_exponent_negatives():
    # the reason for Parser: argparse 3.11's own pattern takes -1e6 for an option
    p = argparse.ArgumentParser()
    p.add_argument("--kp", type=float)
    with pytest.raises(SystemExit):
        p.parse_args(["--kp", "-1e6"])


@pytest.mark.parametrize("argv, dest, value", [
    (["closed-loop", "--example", "box-beam", "--kp", "-1e6"], "kp", -1e6),
    (["closed-loop", "--example", "box-beam", "--kp", "-2.5E+5", "--kv", "1e-3"], "kp", -2.5e5),
    (["closed-loop", "--example", "box-beam", "--kp", "-.5"], "kp", -0.5),
    (["gain-sweep", "--example", "box-beam", "--gain", "kp", "--range", "-1e6", "-1.5e3", "--out", "x.png"],
     "range", [-1e6, -1.5e3]),
    (["gain-sweep", "--example", "box-beam", "--gain", "kp", "--ply-angles", "-1.5e1", "-30", "--range", "0", "1",
      "--out", "x.png"], "ply_angles", [-15.0, -30.0]),
    (["modes", "--example", "box-beam", "--ply-angle", "-4.5e1"], "ply_angle", -45.0),
    (["section", "--example", "box-beam", "--ply-angle", "-30."], "ply_angle", -30.0),
    (["sensitivity", "--example", "box-beam", "--ply-angle", "-1e1"], "ply_angle", -10.0),
    (["timoshenko", "--gain", "-2.5e-1"], "gain", -0.25),
    (["timoshenko", "--sign", "-1"], "sign", -1),
    (["response", "--example", "box-beam", "--points", "1e3", "--out", "x.png"], "points", 1000),
])
def test_negative_and_exponent_numbers_parse(argv, dest, value):
    args = build_parser().parse_args(argv)
    assert getattr(args, dest) == value


def test_a_six_vector_of_negative_exponents_parses():
    # e.g. a tip load: every subparser gets the widened pattern (add_subparsers uses the parent's class)
    p = Parser(prog="t")
    sub = p.add_subparsers(dest="command")
    s = sub.add_parser("static")
    assert isinstance(s, Parser)
    s.add_argument("--tip-load", type=Number(float), nargs=6)
    assert p.parse_args(["static", "--tip-load", "0", "-1e3", "0", "0", "-2.5E-1", "0"]).tip_load == [
        0.0, -1000.0, 0.0, 0.0, -0.25, 0.0]


def test_number_type():
    assert Number(int)("1e3") == 1000 and Number(int)("-7") == -7 and Number(float)("-1e-3") == -1e-3
    for kind, text in ((int, "1.5"), (float, "inf"), (float, "-nan"), (float, "abc")):
        with pytest.raises(argparse.ArgumentTypeError, match=repr(text)):
            Number(kind)(text)
    with pytest.raises(ValueError, match=r"--kv=-0.5 s must be non-negative"):
        Number(float, 0.0, unit="s").check("--kv", -0.5)
    with pytest.raises(ValueError, match=r"--points=1 must be >= 2"):
        Number(int, 2).check("--points", [3, 1])
    Number(float, 0.0, strict=True).check("--t-end", 1e-9)  # in range: no error


def test_timoshenko_choices_match_the_model():
    from jaxbeam.cases import timoshenko as tb
    from jaxbeam.cli import timoshenko as cli

    assert cli.LAYUPS == tuple(sorted(tb.LAYUPS)) and cli.METHODS == tuple(tb.METHODS)


# --- lazy package ------------------------------------------------------------------------------------------


def test_import_jaxbeam_imports_neither_jax_nor_numpy_and_lists_every_name():
    proc = _python("""
        import sys, jaxbeam
        print("jax" in sys.modules, "numpy" in sys.modules, set(jaxbeam.__all__) <= set(dir(jaxbeam)))
        """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False", "False", "True"]


def test_old_path_imported_first_does_not_hide_the_function():
    # `import jaxbeam.modes` (the deprecated stub) must not bind the package attribute `modes` to the stub
    proc = _python("""
        import sys, jaxbeam
        import jaxbeam.modes
        stub_in_place = sys.modules["jaxbeam.modes"].__doc__.startswith("Deprecated")
        print(stub_in_place, "modes" in vars(jaxbeam), "jax" in sys.modules, jaxbeam.modes.__module__)
        """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True", "False", "False", "jaxbeam.dynamics.modes"]


@pytest.mark.parametrize("jax_first", [False, True])
def test_float64_whichever_is_imported_first(jax_first):
    proc = _python(f"""
        {"import jax" if jax_first else ""}
        import jaxbeam
        import jax, jax.numpy as jnp
        print(jnp.zeros(1).dtype, jax.config.jax_enable_x64, jaxbeam.isotropic(E=70e9, nu=0.3, rho=2700.0).E1.dtype)
        """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["float64", "True", "float64"]


@pytest.mark.slow  # imports the whole package in a fresh interpreter (~3 s)
def test_first_use_inside_a_jit_trace_builds_no_tracer_constants():
    proc = _python("""
        import jax, jax.numpy as jnp
        import jaxbeam

        @jax.jit
        def f(x):
            return x * jaxbeam.GRAPHITE_EPOXY_TABLE_3_1.E1   # first attribute access: inside the trace
        f(1.0)
        leaves = jax.tree.leaves(jaxbeam.GRAPHITE_EPOXY_TABLE_3_1)
        print(any(isinstance(v, jax.core.Tracer) for v in leaves), float(f(2.0)) / float(f(1.0)))
        b = jaxbeam.diamond_wing(15.0)     # module constants usable outside the trace afterwards
        print(jaxbeam.frequencies(b, n_terms=4).shape[0] > 0)
        """, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False", "2.0", "True"]


# --- the compilation cache ---------------------------------------------------------------------------------


def test_cache_dir_rules(tmp_path):
    home = {"HOME": str(tmp_path)}
    assert _config.cache_dir(home) == (str(tmp_path / ".cache" / "jaxbeam" / "jax"), "jaxbeam")
    xdg = {**home, "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    assert _config.cache_dir(xdg).path == str(tmp_path / "xdg" / "jaxbeam" / "jax")
    assert _config.cache_dir({**home, "XDG_CACHE_HOME": "relative/dir"}).path.startswith(str(tmp_path))  # XDG spec
    mine = {**xdg, "JAXBEAM_CACHE_DIR": str(tmp_path / "mine")}
    assert _config.cache_dir(mine) == (str(tmp_path / "mine"), "JAXBEAM_CACHE_DIR")
    assert _config.cache_dir({**home, "JAXBEAM_CACHE_DIR": "~/c"}).path == os.path.expanduser("~/c")
    for off in ("1", "true", "yes"):
        assert _config.cache_dir({**mine, "JAXBEAM_NO_CACHE": off}) == (None, "JAXBEAM_NO_CACHE")
    assert _config.cache_dir({**mine, "JAXBEAM_NO_CACHE": "0"}).path == str(tmp_path / "mine")
    # the user's own JAX setting wins over everything jaxbeam would do (and jaxbeam then changes nothing)
    user = {**mine, "JAXBEAM_NO_CACHE": "1", "JAX_COMPILATION_CACHE_DIR": "/u"}
    c = _config.cache_dir(user)
    assert c.path == "/u" and not c.ours
    c = _config.cache_dir(mine, jax_dir="/from/jax/config")
    assert c.path == "/from/jax/config" and not c.ours
    assert _config.cache_dir({**mine, "JAX_ENABLE_COMPILATION_CACHE": "false"}).path is None
    assert _config.cache_dir(mine, jax_enabled=False).path is None


def test_default_cache_reaches_jax_and_child_processes(tmp_path):
    proc = _python("""
        import os, subprocess, sys
        import jaxbeam
        import jax
        child = subprocess.run([sys.executable, "-c",
                                "import os, jaxbeam; print(os.environ['JAX_COMPILATION_CACHE_DIR'])"],
                               capture_output=True, text=True)
        print(os.environ["JAX_COMPILATION_CACHE_DIR"], jax.config.jax_compilation_cache_dir,
              jax.config.jax_persistent_cache_min_compile_time_secs, child.stdout.strip())
        """, {"XDG_CACHE_HOME": str(tmp_path)})
    assert proc.returncode == 0, proc.stderr
    want = str(tmp_path / "jaxbeam" / "jax")
    assert proc.stdout.split() == [want, want, "0.0", want]
    assert (tmp_path / "jaxbeam" / "jax").is_dir()


def test_user_jax_cache_setting_wins(tmp_path):
    proc = _python(f"""
        import os, jax
        jax.config.update("jax_compilation_cache_dir", {str(tmp_path / "user")!r})
        import jaxbeam
        print(jax.config.jax_compilation_cache_dir, os.environ.get("JAX_COMPILATION_CACHE_DIR"),
              jax.config.jax_persistent_cache_min_compile_time_secs)
        """, {"JAXBEAM_CACHE_DIR": str(tmp_path / "jb")})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [str(tmp_path / "user"), "None", "1.0"]
    assert not (tmp_path / "jb").exists()


def test_env_user_cache_and_no_cache_switch(tmp_path):
    code = "import os, jaxbeam; print(os.environ.get('JAX_COMPILATION_CACHE_DIR'), " \
           "os.environ.get('JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS'), jaxbeam._config.choice.source)"
    proc = _python(code, {"JAX_COMPILATION_CACHE_DIR": str(tmp_path / "u"), "JAXBEAM_CACHE_DIR": str(tmp_path)})
    assert proc.stdout.split()[:2] == [str(tmp_path / "u"), "None"], proc.stderr
    proc = _python(code, {"XDG_CACHE_HOME": str(tmp_path), "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "2"})
    assert proc.stdout.split() == [str(tmp_path / "jaxbeam" / "jax"), "2", "jaxbeam"], proc.stderr  # user's minimum
    proc = _python(code, {"JAXBEAM_NO_CACHE": "1", "XDG_CACHE_HOME": str(tmp_path)})
    assert proc.stdout.split() == ["None", "None", "JAXBEAM_NO_CACHE"], proc.stderr
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    proc = _python(code, {"JAXBEAM_CACHE_DIR": str(blocker / "cache")})  # cannot be created: run without
    assert proc.stdout.split()[:3] == ["None", "None", "off:"], proc.stderr


# --- BLAS threads ------------------------------------------------------------------------------------------


def test_blas_threads_default_to_one_and_a_user_value_wins():
    code = "import os, jaxbeam; print([os.environ.get(v) for v in jaxbeam._config.BLAS_THREAD_VARS])"
    assert _python(code).stdout.strip() == "['1', '1', '1']"
    # OpenBLAS falls back to OMP_NUM_THREADS: one user value leaves all three alone
    assert _python(code, {"OMP_NUM_THREADS": "2"}).stdout.strip() == "[None, '2', None]"


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="OpenBLAS runs one thread anyway")
def test_blas_limited_at_run_time_when_numpy_came_first():
    code = """
        import numpy
        from threadpoolctl import threadpool_info
        import jaxbeam
        print(sorted({i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}))
        """
    assert _python(code).stdout.strip() == "[1]"
    assert _python(code, {"OPENBLAS_NUM_THREADS": "2"}).stdout.strip() == "[2]"  # the user's value
