"""Compatibility module: the data layer is the package :mod:`rlwpr.data`.

``from rlwpr.datasets import Dataset, load_dataset, make_dataset, save_dataset, FIELDS``
keeps working; ``FIELDS`` is the PUMA 560 sets' field table
(:data:`rlwpr.data.puma.PUMA_FIELDS`). New code imports from :mod:`rlwpr.data`.
"""

from __future__ import annotations

from .data.format import FORMAT_NAME, FORMAT_VERSION, Dataset, load_dataset, save_dataset
from .data.puma import PUMA_FIELDS as FIELDS
from .data.puma import make_dataset, plan_movement_lengths

__all__ = [
    "FIELDS",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "Dataset",
    "load_dataset",
    "make_dataset",
    "plan_movement_lengths",
    "save_dataset",
]
