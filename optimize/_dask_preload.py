"""Preload of every Dask worker jaxbeam starts (``distributed.worker.preload``, :func:`optimize.engine.engine`).

The workers of a local cluster are in the terminal's process group, so Ctrl-C reaches them as well as the command.
The command handles it (it cancels what is in flight and shuts the cluster down, :mod:`optimize.engine`); a worker
that also raised ``KeyboardInterrupt`` would only print a traceback while it is being shut down. So workers ignore
SIGINT; they stop when their nanny tells them to, or by SIGTERM/SIGKILL.
"""

import signal
import threading


def dask_setup(worker) -> None:  # noqa: ARG001 - Dask's preload hook
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
