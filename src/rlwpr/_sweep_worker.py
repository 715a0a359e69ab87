"""Preload of the worker processes of ``rlwpr sweep``'s local cluster.

Ctrl-C in a terminal sends SIGINT to the whole foreground process group, so the
local cluster's worker processes would each die with a KeyboardInterrupt
traceback. The driver handles Ctrl-C (cancels the tasks, keeps the finished rows,
closes the cluster); its workers ignore SIGINT. Dask calls :func:`dask_setup` in
every worker process it starts, including ones restarted after a crash.
"""

from __future__ import annotations

import signal
from typing import Any


def dask_setup(worker: Any = None) -> None:
    """Ignore SIGINT in this worker process (the driver stops the cluster)."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # pragma: no cover - not the main thread: nothing to do
        pass
