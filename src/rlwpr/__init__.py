"""rlwpr: incremental local learning (LWPR, RFWR) and its recurrent extension RLWPR.

The learner needs only numpy and numba::

    from rlwpr import LWPR, RFWR, RLWPR, SSGPR, load

The scikit-learn wrappers (``LWPRRegressor``, ``RFWRRegressor``,
``RLWPRRegressor``) need scikit-learn (``pip install 'rlwpr[sklearn]'``) and are
imported on first use; the simulated robot lives in ``rlwpr.robots`` and
``rlwpr.sim`` (``pip install 'rlwpr[robot]'``).
"""

from __future__ import annotations

import os as _os
import signal as _signal
import sys as _sys
from typing import Any

if _os.path.basename(_sys.argv[0] if _sys.argv else "") == "rlwpr" and \
        _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
    # the ``rlwpr`` command: Ctrl-C while the imports below run (seconds: numba, numpy)
    # exits 130 with one line instead of a traceback; rlwpr.cli.main restores Python's
    # handler once it runs (and reports interrupts of the commands itself)
    def _interrupted_at_start(*_: Any) -> None:
        _os.write(2, b"rlwpr: interrupted\n")
        _os._exit(130)

    _signal.signal(_signal.SIGINT, _interrupted_at_start)

from ._version import __version__ as __version__
from .fuzzy import from_rules
from .io import load, save
from .lwpr import LWPR, RFWR
from .network import Network, suggest_init_D
from .recurrent import RLWPR, split_sequences
from .semiparametric import SemiparametricDynamics
from .ssgpr import SSGPR

__all__ = [
    "LWPR",
    "RFWR",
    "RLWPR",
    "SSGPR",
    "LWPRRegressor",
    "Network",
    "RFWRRegressor",
    "RLWPRRegressor",
    "SSGPRRegressor",
    "SemiparametricDynamics",
    "SemiparametricRegressor",
    "from_rules",
    "load",
    "save",
    "split_sequences",
    "suggest_init_D",
]

_SKLEARN_NAMES = {"LWPRRegressor", "RFWRRegressor", "RLWPRRegressor", "SSGPRRegressor",
                  "SemiparametricRegressor"}


def __getattr__(name: str) -> Any:
    if name in _SKLEARN_NAMES:
        try:
            from . import sklearn as _sk
        except ModuleNotFoundError as exc:  # pragma: no cover - depends on the environment
            raise ImportError(
                f"{name} needs scikit-learn: pip install 'rlwpr[sklearn]'") from exc
        return getattr(_sk, name)
    raise AttributeError(f"module 'rlwpr' has no attribute {name!r}")
