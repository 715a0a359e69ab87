"""rlwpr: incremental local learning (LWPR, RFWR) and its recurrent extension RLWPR.

The learner needs only numpy and numba::

    from rlwpr import LWPR, RFWR, RLWPR, SSGPR, load

The scikit-learn wrappers (``LWPRRegressor``, ``RFWRRegressor``,
``RLWPRRegressor``) need scikit-learn (``pip install 'rlwpr[sklearn]'``) and are
imported on first use; the simulated robot lives in ``rlwpr.robots`` and
``rlwpr.sim`` (``pip install 'rlwpr[robot]'``).
"""

from __future__ import annotations

from typing import Any

from ._version import __version__ as __version__
from .fuzzy import from_rules
from .io import load, save
from .lwpr import LWPR, RFWR
from .network import Network, suggest_init_D
from .recurrent import RLWPR, split_sequences
from .ssgpr import SSGPR

_LAZY = {"SemiparametricDynamics": ".semiparametric"}  # needs Pinocchio: imported on use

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
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    if name in _SKLEARN_NAMES:
        try:
            from . import sklearn as _sk
        except ModuleNotFoundError as exc:  # pragma: no cover - depends on the environment
            raise ImportError(
                f"{name} needs scikit-learn: pip install 'rlwpr[sklearn]'") from exc
        return getattr(_sk, name)
    raise AttributeError(f"module 'rlwpr' has no attribute {name!r}")
