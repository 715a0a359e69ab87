"""LWPR and RFWR: the two feed-forward local-model types on one RF machinery.

Both are :class:`rlwpr.network.Network` with a different local model:

* :class:`LWPR` — partial least squares along a growing number of projections
  (Vijayakumar, D'Souza & Schaal 2005; ``lwpr.md`` §4-§7): O(n) per RF and update.
* :class:`RFWR` — full weighted recursive least squares on ``[x − c; 1]``
  (Schaal & Atkeson 1998; ``lwpr.md`` §8): O(n²) per RF and update, the reference
  for low input dimension and the most direct map to fuzzy rules.

Activation, creation, pruning, forgetting and distance-metric learning are the
same compiled code for both (``rlwpr._kernels``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

from . import _layout as L
from . import _params as P
from ._mixins import SaveAndRules
from .linear_part import LinearPart
from .network import Array, Network, network_class


@network_class
class LWPR(LinearPart, SaveAndRules, Network):
    """Locally Weighted Projection Regression.

    ``LWPR(n_in, n_out=1, **params)`` with the parameters of ``lwpr.md`` §3
    (defaults of the reference library): init_D, init_alpha, penalty, w_gen,
    w_prune, add_threshold, diag_only, update_D, meta, meta_rate, init_lambda,
    final_lambda, tau_lambda, init_S2, kernel ("gaussian" | "bisquare"),
    w_cutoff, prune_rule ("wider", the default and the C library's rule: of
    the two most active RFs, delete the most active one if its trace(D) is
    strictly smaller, else the second; "narrower", the papers' reading: delete
    the one with the larger trace(D)), max_rfs,
    add_projections, template_projections (True, the C library: an RF created
    from a template takes the template's number of projections; False: 2),
    norm_in, norm_out, ``robust`` (None, or c > 0: each
    target is limited to ŷ ± c·confidence before it is learned, bounding an
    outlier's influence; docs/robustness.md); and ``linear`` (default False): a global
    linear part learned on-line by recursive least squares, the RFs learning the
    residual, so where it has no RFs the network predicts the linear fit instead of
    0 (``linear_lambda`` its forgetting factor, ``linear_P0`` its initial inverse
    covariance; see :mod:`rlwpr.linear_part`). It helps where test inputs share the
    training's region (E1 task: 8× lower test nMSE at the quick size); it hurts
    where they leave it and the global fit extrapolates (the KUKA log's last 30 %
    of each trajectory: 1.4× higher; ``benchmarks/lwpr_linear.py``) — compare both
    on a held-out final stretch of the data.

    Example::

        model = LWPR(2, 1, init_D=50.0, init_alpha=250.0, w_gen=0.2)
        for x, y in stream:
            y_while_learning = model.update(x, y)
        y_hat, conf = model.predict(X_test, return_conf=True)
    """

    _LM: ClassVar[int] = L.LM_PLS
    _PARAMETERS: ClassVar[dict[str, P.Param]] = {**P.BASE, **P.LINEAR}
    _DEFAULTS: ClassVar[dict[str, Any]] = P.defaults(_PARAMETERS)


@network_class
class RFWR(LinearPart, SaveAndRules, Network):
    """Receptive Field Weighted Regression: LWPR's RFs with full local regression.

    Same parameters as :class:`LWPR` (add_threshold and add_projections have no
    effect) plus ``init_P`` (default 1e4): the initial inverse covariance of each
    local recursive least squares, ``P = init_P·I`` on normalised data, i.e. a
    ridge of 1/init_P.
    """

    _LM: ClassVar[int] = L.LM_RLS
    _PARAMETERS: ClassVar[dict[str, P.Param]] = {**P.BASE, **P.RFWR_ONLY, **P.LINEAR}
    _DEFAULTS: ClassVar[dict[str, Any]] = P.defaults(_PARAMETERS)

    def _extra_prm(self, prm: Array, v: Mapping[str, Any]) -> None:
        prm[L.P_RLS_P0] = v["init_P"]
