"""``jaxbeam`` command line: a thin argparse front end (all numerics live in the library).

Subcommands: ``modes``, ``section``, ``validate`` and, where their modules are present, ``timoshenko``
(:mod:`jaxbeam.cli.timoshenko`) and the control commands of :mod:`jaxbeam.cli.control`.

The command line answers at once where it can: building the parser, ``--help``, ``--version``, usage errors,
out-of-range option values and unreadable or invalid TOML files import no JAX (importing it costs ~1.3 s);
every import of the model is inside a command function, after the checks.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import re
import sys

import numpy as np

#: a number as an option value: -1, -1.5, -.5, -1e6, -1.5E-3 (argparse's own pattern misses exponents)
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


class Parser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` that reads negative numbers in every form as option values.

    argparse takes an argument that starts with ``-`` for an option unless it matches its negative-number
    pattern, which in Python 3.11 is ``^-\\d+$|^-\\d*\\.\\d+$``: ``--kp -1e6`` or ``--range -1e6 0`` fail with
    "expected one argument". No jaxbeam option string looks like a number, so a wider pattern is safe.
    Subparsers are made with the parent's class (``add_subparsers(parser_class=...)`` defaults to it).
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER


class Number:
    """An argparse ``type=``: parses an int or float (``1e3`` is a valid int) and rejects NaN and inf at
    parse time; :meth:`check` tests the range after parsing, before any model is built.

    Args:
        kind: ``int`` or ``float``.
        minimum: smallest allowed value (None: any).
        strict: the value must exceed ``minimum`` rather than reach it.
        unit: printed after the value in messages (SI).
        why: appended to the range message.
    """

    def __init__(self, kind=float, minimum=None, *, strict=False, unit="", why=""):
        self.kind, self.minimum, self.strict, self.unit, self.why = kind, minimum, strict, unit, why
        self.__name__ = kind.__name__  # argparse names the type in its own messages

    def __call__(self, text: str):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
        if self.kind is int:
            if not value.is_integer():
                raise argparse.ArgumentTypeError(f"{text!r} is not an integer")
            return int(text) if re.fullmatch(r"[-+]?\d+", text.strip()) else int(value)
        return value

    def check(self, option: str, value) -> None:
        """``ValueError`` naming the option and the value when ``value`` (or any of a list) is out of range."""
        if self.minimum is None or value is None:
            return
        for v in value if isinstance(value, list) else [value]:
            if v < self.minimum or (self.strict and v == self.minimum):
                unit = f" {self.unit}" if self.unit else ""
                if self.minimum == 0:
                    rule = "positive" if self.strict else "non-negative"
                else:
                    rule = f"{'>' if self.strict else '>='} {self.minimum}"
                raise ValueError(f"{option}={v!r}{unit} must be {rule}" + (f" ({self.why})" if self.why else ""))


#: shared option types
ANGLE = Number(float)  # deg, any sign
COUNT = Number(int, 1)
POINTS = Number(int, 2)
WORKERS = Number(int, 1)
#: = jaxbeam.structure.discretisation.MAX_N_TERMS (importing it would import JAX; tests/test_bad_inputs.py checks
#: that the two agree)
MAX_N_TERMS = 40


def check_n_terms(args) -> None:
    """``ValueError`` when the command's ``--n-terms`` (any subcommand that has one) is outside [1, MAX_N_TERMS]."""
    n = getattr(args, "n_terms", None)
    if n is None:
        return
    if n < 1:
        raise ValueError(f"--n-terms={n} must be >= 1")
    if n > MAX_N_TERMS:
        raise ValueError(f"--n-terms={n} exceeds MAX_N_TERMS = {MAX_N_TERMS} (Galerkin terms per field; beyond it "
                         "the matrices stop being a beam model and become a memory problem)")


def check_values(parser: argparse.ArgumentParser, args) -> None:
    """Run :meth:`Number.check` on every option of the chosen subcommand (``ValueError`` on the first bad one)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    command = getattr(args, "command", None)
    if not subs or command not in subs[0].choices:
        return
    for action in subs[0].choices[command]._actions:
        if isinstance(action.type, Number) and action.option_strings:
            action.type.check(action.option_strings[0], getattr(args, action.dest, None))


class _Version(argparse.Action):
    """``--version``: jaxbeam, jax and jaxlib from package metadata and the process settings; imports no JAX."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        parser._print_message(version_text() + "\n", sys.stdout)  # stdout, like argparse's own version action
        parser.exit(0)


def version_text() -> str:
    from jaxbeam import _config
    from jaxbeam.provenance import _version

    lines = [f"jaxbeam {_version('jaxbeam')} (jax {_version('jax')}, jaxlib {_version('jaxlib')}, "
             f"Python {sys.version.split()[0]})"]
    lines += [f"  {k}: {v}" for k, v in _config.describe().items()]
    return "\n".join(lines)


def _add_design_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("design", nargs="?", help="DESIGN.toml (see README)")
    p.add_argument("--example", choices=["box-beam", "diamond-wing"], help="a built-in thesis design instead of a file")
    p.add_argument("--ply-angle", type=ANGLE, default=None, metavar="DEG", help="[theta]6 ply angle for --example (deg, default 0)")
    add_theory_arg(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")


#: ``jaxbeam.structure.section.THEORIES`` without importing it (tests/test_startup.py checks they match)
THEORIES = ("librescu-song", "shear-flow")


def add_theory_arg(p: argparse.ArgumentParser) -> None:
    """``--theory``: the section theory; overrides the file's ``[section] theory`` / ``[model] theory``."""
    p.add_argument("--theory", choices=THEORIES, default=None,
                   help="section theory (overrides the file's; default the file's, else librescu-song, the "
                        "thesis's): shear-flow matches VABS for off-axis lay-ups (docs/theory.md section 10)")


def load_design_from_args(args):
    """The :class:`~jaxbeam.design.file.Design` named by ``design`` or ``--example`` (exactly one).

    The choice, and reading the file (an unreadable file, invalid TOML), are checked before the model is
    imported."""
    if (args.design is None) == (args.example is None):
        raise ValueError("give either a DESIGN.toml file or --example NAME (not both)")
    if args.example is not None:
        from jaxbeam.design.file import example_design

        return example_design(args.example, 0.0 if args.ply_angle is None else args.ply_angle)
    if args.ply_angle is not None:
        raise ValueError("--ply-angle applies to --example only; set angles_deg in the design file")
    from jaxbeam.io.toml import read_toml  # no JAX

    data = read_toml(args.design)
    from jaxbeam.design.file import parse_design

    return parse_design(data, source=str(args.design))


def discretisation_from_args(args, design):
    """The command line's ``--n-terms``/``--model``, else the design's ``[analysis]``, else the defaults."""
    from jaxbeam.structure.discretisation import Discretisation

    base = design.analysis if design.analysis is not None else Discretisation()
    return base.replace(n_terms=getattr(args, "n_terms", None), model=getattr(args, "model", None),
                        theory=getattr(args, "theory", None))


def _cmd_variables(args) -> int:
    d = load_design_from_args(args)
    from jaxbeam.design.parameters import parameters

    ps = parameters(d)
    if args.json:
        print(json.dumps([p.as_dict() for p in ps]))
        return 0
    print(f"{d.source}: {len(ps)} design variables (walls from 0, plies from 1 inner to outer)")
    w = max(len(p.name) for p in ps)
    for p in ps:
        v = "(differs)" if p.value is None else f"{p.value:.8g}"
        print(f"  {p.name:<{w}}  {p.unit:<7} {v:>14}  {p.description}")
    return 0


def _cmd_modes(args) -> int:
    d = load_design_from_args(args)
    from jaxbeam.dynamics.modes import modes
    from jaxbeam.structure.discretisation import warn_dropped

    disc = discretisation_from_args(args, d)
    args.n_terms, args.model = disc.n_terms, disc.model
    warn_dropped(d.beam, disc.model, d.source, theory=disc.theory)
    m = modes(d.beam, n_terms=disc.n_terms, model=disc.model, theory=disc.theory)
    f = np.asarray(m.frequencies)
    labels = m.labels()
    k = min(args.count, f.size)
    conv = None
    if args.convergence:
        from jaxbeam.dynamics.convergence import convergence

        conv = convergence(d, discretisation=disc, n_modes=k, piezo=False)  # modes: the host beam
    if args.json:
        from jaxbeam.provenance import provenance

        out = {"frequencies_rad_s": f[:k].tolist(), "labels": labels[:k], "n_terms": args.n_terms, "model": args.model,
               "theory": disc.theory}
        if conv is not None:
            out["convergence"] = conv.as_dict()
        out["provenance"] = provenance("jaxbeam modes", model=disc.model, n_terms=disc.n_terms, design=d.source,
                                       theory=disc.theory)
        print(json.dumps(out))
        return 0
    print(f"{d.source}: {args.model} model, n_terms = {args.n_terms}, {disc.theory} section")
    print(f"{'mode':>4}  {'omega (rad/s)':>14}  {'f (Hz)':>12}  label        energy shares ({', '.join(m.groups)})")
    shares = m.cluster_shares()
    for i in range(k):
        sh = " ".join(f"{s:5.3f}" for s in shares[i])
        print(f"{i + 1:>4}  {f[i]:14.4f}  {f[i] / (2 * np.pi):12.4f}  {labels[i]:<11}  {sh}")
    if conv is not None:
        print(f"convergence, n_terms {disc.n_terms} -> {disc.n_terms + 2}: relative frequency change "
              + ", ".join(f"{c:.1e}" for c in conv.frequency_change)
              + ("  (converged to 1e-5)" if conv.converged else "  (NOT converged to 1e-5: raise --n-terms)"))
    return 0


def _cmd_section(args) -> int:
    d = load_design_from_args(args)
    import jax

    from jaxbeam.structure import section_matrices as sm
    from jaxbeam.structure.section import STRAIN_NAMES, section_properties

    theory = discretisation_from_args(args, d).theory
    # one compiled program (a hit in the persistent cache after the first run) instead of ~150 op-by-op ones:
    # 0.24 s instead of 1.1 s with a warm cache
    sec = jax.jit(section_properties, static_argnames=("n_gauss", "theory"))(d.beam.points, d.beam.walls,
                                                                              theory=theory)
    a, b = np.asarray(sec.a), np.asarray(sec.b)
    compliance = np.asarray(sm.classical_compliance(a))
    out = {
        "theory": theory,
        "a": {f"a{i + 1}{j + 1}": float(a[i, j]) for i in range(7) for j in range(7)},
        "b": {f"b{i + 1}": float(b[i]) for i in range(18)},
        "area": float(sec.area),
        "perimeter": float(sec.perimeter),
        "psi": np.asarray(sec.psi).tolist(),
        "centroid": np.asarray(sec.centroid).tolist(),
        "classical": {"order": list(sm.CLASSICAL_ORDER), "compliance": compliance.tolist(),
                      "stiffness": np.linalg.inv(compliance).tolist(),
                      "units": "N, N m, N m^2 (compliance: their inverses); signs per docs/theory.md section 10.4"},
        "timoshenko": {"order": list(sm.TIMOSHENKO_ORDER), "strains": [sm.STRAIN_OF[k] for k in sm.TIMOSHENKO_ORDER],
                       "stiffness": np.asarray(sm.timoshenko_stiffness(a)).tolist(),
                       "mass": np.asarray(sm.timoshenko_mass(sec.mu)).tolist(),
                       "units": "per unit length: stiffness N, N m, N m^2; mass kg/m, kg, kg m"},
    }
    if args.json:
        from jaxbeam.provenance import provenance

        print(json.dumps({**out, "provenance": provenance("jaxbeam section", design=d.source, theory=theory)}))
        return 0
    print(f"{d.source}: {theory} section, enclosed area {out['area']:.6g} m^2, perimeter {out['perimeter']:.6g} m")
    print("stiffness quantities a_ij (SI; indices 1..7 = " + ", ".join(STRAIN_NAMES) + ")")
    for i in range(7):
        print("  " + " ".join(f"{a[i, j]:12.5g}" for j in range(7)))
    print("reduced mass terms b_i (SI)")
    for i in range(0, 18, 6):
        print("  " + "  ".join(f"b{k + 1}={b[k]:.6g}" for k in range(i, i + 6)))
    print("classical compliance (" + ", ".join(sm.CLASSICAL_ORDER) + "; 1/N, 1/(N m), 1/(N m^2))")
    for row in compliance:
        print("  " + " ".join(f"{v:12.5g}" for v in row))
    return 0


def _cmd_validate(args) -> int:
    from jaxbeam.cases.validation import all_rows

    rows = all_rows()
    bad = [r for r in rows if not r["ok"]]
    if args.json:
        from jaxbeam.provenance import provenance

        print(json.dumps({"rows": rows, "failed": len(bad), "provenance": provenance("jaxbeam validate")}))
    else:
        print(f"{'table':<14} {'case':<46} {'quantity':<26} {'column':<18} {'ours':>14} {'published':>14} {'error %':>9} {'tol %':>7}  ")
        for r in rows:
            tol = "-" if r["tolerance"] is None else f"{100 * r['tolerance']:.4g}"
            flag = "" if r["ok"] else "  FAIL"
            print(
                f"{r['table']:<14} {r['case']:<46} {r['quantity']:<26} {r['column']:<18} {r['ours']:14.6g} "
                f"{r['published']:14.6g} {100 * r['error']:9.4f} {tol:>7}{flag}"
            )
        checked = [r for r in rows if r["tolerance"] is not None]
        print(f"{len(checked) - len(bad)} of {len(checked)} checked values within tolerance ({len(rows) - len(checked)} reported only)")
    return 1 if bad else 0


_PLUGINS = ("jaxbeam.cli.timoshenko", "jaxbeam.cli.control", "jaxbeam.cli.static", "optimize.cli", "jaxbeam.cli.figures")


def build_parser() -> argparse.ArgumentParser:
    """The ``jaxbeam`` parser with every subcommand (the plug-ins' modules import no JAX at module level)."""
    parser = Parser(
        prog="jaxbeam",
        description="Differentiable thin-walled composite beam model (Librescu-Song theory): modes, section constants, validation.",
    )
    parser.add_argument("--version", action=_Version,
                        help="print the jaxbeam, jax and jaxlib versions and the process settings, and exit")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("modes", help="natural frequencies and mode labels")
    _add_design_args(p)
    p.add_argument("--n-terms", type=Number(int), default=None, help="Galerkin terms per field (default [analysis], else 10)")
    p.add_argument("--model", default=None, choices=["shearable", "unshearable", "extension-twist", "full"],
                   help="Galerkin model (default [analysis], else shearable)")
    p.add_argument("--count", type=COUNT, default=8, help="how many of the lowest modes to list (default 8)")
    p.add_argument("--convergence", action="store_true", help="also report the change from n_terms to n_terms + 2")
    p.set_defaults(func=_cmd_modes)

    p = sub.add_parser("section", help="cross-section constants a_ij, b_i, area, perimeter")
    _add_design_args(p)
    p.set_defaults(func=_cmd_section)

    p = sub.add_parser("variables", help="every named design variable of a design (name, unit, value, description)")
    _add_design_args(p)
    p.set_defaults(func=_cmd_variables)

    p = sub.add_parser("validate", help="reproduce the published tables; non-zero exit if any value is out of tolerance")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_cmd_validate)

    for name in _PLUGINS:
        try:
            mod = importlib.import_module(name)
        except ImportError:
            continue
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    import warnings

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        check_n_terms(args)
    except ValueError as err:  # a usage error, like argparse's own (SystemExit 2)
        parser.exit(2, f"jaxbeam: error: {err}\n")
    plain = warnings.formatwarning  # one line per warning while the command runs, restored after
    warnings.formatwarning = lambda msg, cat, *a, **k: f"jaxbeam: warning: {msg}\n"
    try:
        check_values(parser, args)  # option ranges, before any model is imported
        return int(args.func(args) or 0)
    except ValueError as err:
        print(f"jaxbeam: error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `jaxbeam … | head`: the reader left; not an error of ours
        sys.stderr.close()
        return 0
    except OSError as err:  # a full disk, a folder that vanished, a permission: one line, not a traceback
        where = f" ({err.filename})" if getattr(err, "filename", None) else ""
        print(f"jaxbeam: error: {err.strerror or err}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: one line; commands that keep partial results say where they are
        print("jaxbeam: interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.formatwarning = plain


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
