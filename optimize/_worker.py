"""Sweep worker process: ``python -m optimize._worker`` reads pickled (spec, chunk) requests from stdin
and writes pickled results to stdout, each message length-prefixed (8-byte big-endian size). A reply is
``("ok", outputs, compilations)`` or ``("error", message, compilations)``, with the number of functions the
worker compiled while evaluating that chunk (0 after its first chunk of a spec: the no-recompile check).

Started by :func:`optimize.sweep.evaluate` with ``PJRT_NPROC=1`` and ``OPENBLAS_NUM_THREADS=1`` in its
environment, so no main-module re-import (as multiprocessing's spawn does) is involved.
"""

from __future__ import annotations

import pickle
import struct
import sys


def read_message(stream):
    head = stream.read(8)
    if len(head) < 8:
        return None
    (size,) = struct.unpack(">Q", head)
    return pickle.loads(stream.read(size))


def write_message(stream, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(struct.pack(">Q", len(data)))
    stream.write(data)
    stream.flush()


def main() -> None:
    from optimize.sweep import _evaluate_chunk, compilations  # imports jaxbeam first (float64, PJRT guard)

    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr  # nothing else may write to the result stream
    while True:
        msg = read_message(stdin)
        if msg is None:
            return
        spec, chunk = msg
        before = compilations()
        try:
            out = _evaluate_chunk(spec, chunk)
            write_message(stdout, ("ok", out, compilations() - before))
        except Exception as err:  # reported to the parent, which raises
            write_message(stdout, ("error", f"{type(err).__name__}: {err}", compilations() - before))


if __name__ == "__main__":
    main()
