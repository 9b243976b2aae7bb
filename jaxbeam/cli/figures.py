"""``jaxbeam figures``: regenerate the thesis's results figures from the model (no numerics here).

.. code-block:: bash

    jaxbeam figures                          # every figure into figures/
    jaxbeam figures --out docs/figures --only 4.11 4.12

Writes ``fig_3_3.png`` … ``fig_4_15.png`` (120 dpi) and ``index.md`` (a caption per figure: what it shows, the
parameters, the thesis's ambiguities and whether its stated trends are reproduced, with numbers) into ``--out``,
each file atomically; one progress line per figure on stderr unless ``--quiet``. The figures are
:mod:`jaxbeam.figures`. Building the parser imports no JAX; ``--out`` is checked for writing before anything is
computed (one line, exit 2), an unknown ``--only`` number is a usage error that lists the valid ones.
"""

from __future__ import annotations

import argparse

from jaxbeam.figures import NUMBERS, parse_number


def _figure_number(text: str) -> str:
    try:
        return parse_number(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``figures`` subcommand to an argparse ``subparsers`` object."""
    p = subparsers.add_parser(
        "figures",
        help="regenerate the thesis's results figures (3.3-3.8, 4.3-4.15) as PNGs with captions",
        description="Regenerate every results figure of the thesis (Yildiz 2015) from the model: "
                    + ", ".join(NUMBERS) + ". Writes fig_<chapter>_<n>.png and index.md (captions with the "
                    "parameters, the thesis's ambiguities and whether its trends are reproduced) into --out.",
    )
    p.add_argument("--out", default="figures", metavar="DIR", help="output folder (default figures/)")
    p.add_argument("--only", nargs="+", type=_figure_number, metavar="N",
                   help="only these figures, e.g. --only 4.11 4.12 (valid: " + " ".join(NUMBERS) + ")")
    p.add_argument("--gallery", metavar="FILE.md", default=None,
                   help="also write a gallery page (e.g. docs/gallery.md): every figure with its caption, image "
                        "links relative to the page")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: per figure its number, title, file and caption (implies --quiet)")

    def error(message):
        p.exit(2, f"jaxbeam: error: {message} (see jaxbeam figures --help)\n")

    p.error = error
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from jaxbeam.figures.render import check_writable

    check_writable(args.out)  # before any model is imported or computed (ValueError: one line, exit 2)
    if args.gallery is not None:
        import os

        check_writable(os.path.dirname(os.path.abspath(args.gallery)))
    from jaxbeam.figures.render import generate, write_gallery

    done = []
    generate(args.out, args.only, quiet=args.quiet or args.json, on_figure=done.append)
    if args.gallery is not None:
        write_gallery(args.out, args.gallery)
    if args.json:
        import json
        import os

        from jaxbeam.figures import file_name

        print(json.dumps({"figures": [{"number": r.number, "title": r.title,
                                       "file": os.path.join(args.out, file_name(r.number)), "caption": r.caption}
                                      for r in done],
                          "index": os.path.join(args.out, "index.md"), "gallery": args.gallery}, allow_nan=False))
    return 0


__all__ = ["register", "run"]
