"""Compiled hot path of LWPR, RFWR and RLWPR: one update, one prediction.

Every kernel is ``numba.njit(cache=True)`` and works on the flat state arrays
described in :mod:`rlwpr._layout` (``G``, ``F``, ``S``, ``prm``, ``lay``,
``ws``). No kernel allocates: scratch space is the preallocated workspace
``ws``. Equation and section numbers refer to ``docs/algorithm/lwpr.md``
(LWPR/RFWR) and ``docs/algorithm/rlwpr.md`` (recurrence).

One module per concern (``docs/architecture.md`` has the map):

* receptive-field (RF) machinery shared by every local model: activation
  (:mod:`.activation`, kernels in :mod:`.weights`), neighbour search
  (:mod:`.neighbours`), creation and deletion (:mod:`.lifecycle`), the
  distance-metric gradient step and meta-learning (:mod:`.metric`);
* local models: PLS (LWPR, :mod:`.pls`) and full RLS (RFWR, :mod:`.rls`);
* the recurrent extension (RLWPR, :mod:`.recurrence`), wrapping whichever
  local model;
* the entry points: :mod:`.update`, :mod:`.predict`, :mod:`.slopes`; RLWPR's input box
  (:mod:`.box`).

This package's namespace is what the Python side calls.
"""

from ._config import BAD_X, BAD_Y, BIG_X, BIG_Y, M_MAX, NOT_FAST, OK, RLS_P_MAX, VALUE_MAX
from .activation import _active_set
from .box import clip_to_box, widen_box
from .lifecycle import _init_rf, new_rf
from .neighbours import rebuild_neighbours
from .predict import (
    predict_batch,
    predict_fast,
    predict_one,
    predict_plain,
    predict_rows_output,
)
from .recurrence import _rec_rls, reset_recurrence
from .sample_order import learn_output, learn_samples
from .slopes import jacobian, local_slopes
from .update import update, update_batch, update_fast

__all__ = [
    "BAD_X", "BAD_Y", "BIG_X", "BIG_Y", "M_MAX", "NOT_FAST", "OK", "RLS_P_MAX", "VALUE_MAX",
    "_active_set", "_init_rf", "_rec_rls", "clip_to_box", "jacobian", "learn_output",
    "learn_samples", "local_slopes", "new_rf",
    "predict_batch", "predict_fast", "predict_one", "predict_plain",
    "predict_rows_output",
    "rebuild_neighbours", "reset_recurrence", "update", "update_batch", "update_fast",
    "widen_box",
]
