"""Data sets for the learners: the format, the simulated PUMA 560 sets, robot-log import.

One concern per module:

* :mod:`rlwpr.data.format` — :class:`Dataset` (fields, their provenance, the
  stored split) and its ``.npz`` file format (:func:`save_dataset`, :func:`load_dataset`);
* :mod:`rlwpr.data.puma` — the simulated PUMA 560 reaching sets of experiment E1
  (:func:`make_dataset`);
* :mod:`rlwpr.data.logs` — reading robot logs (CSV, ``.npz``, ROS 1/2 bags of
  ``sensor_msgs/JointState``) into columns (:func:`read_log`);
* :mod:`rlwpr.data.derivatives` — q̈ (and q̇) estimators (:func:`estimator`);
* :mod:`rlwpr.data.importing` — a log → a data set: cleaning, estimation, split
  (:func:`import_log`, the Python side of ``rlwpr import``).

``rlwpr.datasets`` re-exports the names it had before this package existed.
"""

from __future__ import annotations

from .derivatives import DEFAULT_ESTIMATOR, ESTIMATORS, Estimator, estimator
from .format import (
    CORE_FIELDS,
    FORMAT_NAME,
    FORMAT_VERSION,
    Dataset,
    FieldInfo,
    load_dataset,
    save_dataset,
)
from .importing import ImportReport, dataset_from_log, import_log
from .logs import Log, LogError, read_log
from .puma import PUMA_FIELDS, make_dataset, plan_movement_lengths

__all__ = [
    "CORE_FIELDS",
    "DEFAULT_ESTIMATOR",
    "ESTIMATORS",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "PUMA_FIELDS",
    "Dataset",
    "Estimator",
    "FieldInfo",
    "ImportReport",
    "Log",
    "LogError",
    "dataset_from_log",
    "estimator",
    "import_log",
    "load_dataset",
    "make_dataset",
    "plan_movement_lengths",
    "read_log",
    "save_dataset",
]
