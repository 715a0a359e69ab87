"""scikit-learn estimators around the learners (needs ``rlwpr[sklearn]``).

``LWPRRegressor`` and ``RFWRRegressor`` follow scikit-learn's conventions:
parameters stored as given in ``__init__``, validation in ``fit``, learned
state in attributes ending in ``_`` (``model_``, ``n_features_in_``),
``partial_fit`` for incremental learning, ``get_params``/``set_params`` from
``BaseEstimator``. They pass ``sklearn.utils.estimator_checks.check_estimator``
(see ``tests/test_sklearn.py``; no check is marked as an expected failure).

``RLWPRRegressor`` is sequence-aware: ``fit(X, y, groups=...)`` cuts the rows
into trajectories where ``groups`` changes (rows in time order within each),
presents whole trajectories, and ``predict(X, groups=...)`` runs each one from
a reset state. Without ``groups`` the whole X is one trajectory. It does not
claim scikit-learn's i.i.d. estimator contract (its output depends on row
order by design), so it is not run through ``check_estimator``.

``SSGPRRegressor`` wraps :class:`rlwpr.SSGPR` (hyper-parameters by marginal
likelihood in ``fit``, then one pass) and passes ``check_estimator`` too.

The River-style streaming API is here too: ``learn_one(x, y)`` and
``predict_one(x)`` take one sample as a dict ({feature: value}) or a sequence.
For ``RLWPRRegressor`` the stream is one trajectory in time order: every call
is the next time step (``predict_one(x)`` then ``learn_one(x, y)`` on the same
x is one step, as in River's predict-then-learn loop), the recurrent state is
kept between calls, and ``new_trajectory()`` starts another one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted

from .lwpr import LWPR, RFWR
from .network import Network, conf_code
from .recurrent import RLWPR, split_sequences

try:  # scikit-learn >= 1.6
    from sklearn.utils.validation import validate_data as _validate_data
except ImportError:  # pragma: no cover - older scikit-learn
    def _validate_data(est: Any, *args: Any, **kw: Any) -> Any:
        return est._validate_data(*args, **kw)


def _scalar(p: Any) -> Any:
    """One sample's value for a single output as a float, else the (n_out,) array."""
    return float(p) if np.ndim(p) == 0 else p


def _store_params(est: BaseEstimator, params: dict[str, Any]) -> None:
    """scikit-learn's convention: __init__ stores every parameter as given, nothing else."""
    for k, v in params.items():
        if k not in ("self", "__class__"):
            setattr(est, k, v)


class _RegressorBase(RegressorMixin, BaseEstimator):
    _model_class: type[Network] = LWPR

    def _model_params(self, X: np.ndarray) -> dict[str, Any]:
        """The network's parameters among this estimator's: those of the network class's
        parameter table (``_PARAMETERS``, rlwpr._params), which validates them when the
        network is built; n_epochs and random_state are the estimator's own."""
        table = self._model_class._PARAMETERS
        p = {k: v for k, v in self.get_params(deep=False).items() if k in table}
        if isinstance(p["init_D"], str):
            if p["init_D"] != "auto":
                raise ValueError(
                    f"init_D must be a number, an array or 'auto', got {p['init_D']!r}")
            std = X.std(axis=0) if X.shape[0] > 1 else np.ones(X.shape[1])
            std = np.where(std > 1e-12, std, 1.0)
            norm = std if p["norm_in"] is None else np.broadcast_to(
                np.asarray(p["norm_in"], dtype=float), std.shape)
            # one RF about half an input spread wide in every direction
            p["init_D"] = np.diag((norm / (0.5 * std)) ** 2 / X.shape[1])
        return p

    def _new_model(self, X: np.ndarray, n_out: int) -> Network:
        return self._model_class(X.shape[1], n_out, **self._model_params(X))

    def _partial_data(self, X: ArrayLike, y: ArrayLike
                      ) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray]:
        """partial_fit's validation: whether this is the first call (no model yet; the
        input count is then fixed), X and y as validated, and y as a 2-D float array."""
        first = not hasattr(self, "model_")
        X, y = _validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64,
                              reset=first)
        return first, X, y, self._check_y(y)

    def _check_y(self, y: ArrayLike) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        return y.reshape(-1, 1) if y.ndim == 1 else y

    def fit(self, X: ArrayLike, y: ArrayLike) -> _RegressorBase:
        """Learn from (X, y): ``n_epochs`` passes in random order (``random_state``)."""
        X, y = _validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        Y = self._check_y(y)
        model = self._new_model(X, Y.shape[1])
        model.fit(X, Y, epochs=self.n_epochs, shuffle=True, seed=self.random_state)
        self._y_1d = np.ndim(y) == 1
        self.model_ = model  # only a fit that succeeded replaces the model
        return self

    def partial_fit(self, X: ArrayLike, y: ArrayLike) -> _RegressorBase:
        """One pass over (X, y) in the given order; creates the model on the first call."""
        first, X, y, Y = self._partial_data(X, y)
        if first:
            model = self._new_model(X, Y.shape[1])
            model._estimate_norms(X, Y)
        else:
            model = self.model_
            if Y.shape[1] != model.n_out:
                raise ValueError(f"y has {Y.shape[1]} outputs, the model has {model.n_out}")
        model.partial_fit(X, Y)
        if first:  # only a call that succeeded creates the model
            self._y_1d = np.ndim(y) == 1
            self.model_ = model
        return self

    def predict(self, X: ArrayLike, return_conf: bool = False, *, conf_form: str = "c"
                ) -> Any:
        """Predictions (N,) for a single output, else (N, n_out).

        ``return_conf``: also the network's one-sigma confidence (same shape; inf where no
        trustworthy RF is active), of the form ``conf_form`` (``"c"`` or ``"two_pass"``,
        as :meth:`rlwpr.network.Network.predict`)."""
        conf_code(return_conf, conf_form)  # a bad form raises before anything is read
        check_is_fitted(self, "model_")
        X = _validate_data(self, X, reset=False, dtype=np.float64)
        return self._squeeze(self.model_.predict(X, return_conf=return_conf,
                                                 conf_form=conf_form))

    def _squeeze(self, got: Any) -> Any:
        """A model's (N, n_out) prediction, or (prediction, confidence), as the estimator
        returns it: (N,) for a single output fitted on a 1-D y."""
        if isinstance(got, tuple):
            return tuple(a[:, 0] for a in got) if self._y_1d else got
        return got[:, 0] if self._y_1d else got

    # ---- River-style streaming API ----
    def _one(self, x: Mapping[Any, float] | Sequence[float] | np.ndarray) -> np.ndarray:
        if isinstance(x, Mapping):
            if not hasattr(self, "feature_names_one_"):
                self.feature_names_one_ = list(x)
            try:
                vals = [x[k] for k in self.feature_names_one_]
            except KeyError as exc:
                raise ValueError(f"feature {exc} missing from x") from None
            if len(x) != len(vals):
                extra = [k for k in x if k not in set(self.feature_names_one_)]
                raise ValueError(f"unknown feature(s) {extra} in x: the model learns the "
                                 f"features of the first sample, {self.feature_names_one_}")
            x = vals
        return np.asarray(x, dtype=float).reshape(1, -1)

    def learn_one(self, x: Mapping[Any, float] | Sequence[float], y: float | Sequence[float]
                  ) -> _RegressorBase:
        """Learn one sample (River's API): x a dict of features or a sequence."""
        return self.partial_fit(self._one(x), np.atleast_1d(np.asarray(y, dtype=float))
                                .reshape(1, -1) if np.ndim(y) else np.array([float(y)]))

    def predict_one(self, x: Mapping[Any, float] | Sequence[float], return_conf: bool = False,
                    *, conf_form: str = "c") -> Any:
        """Predict one sample (River's API); 0.0 before any learning. ``return_conf``,
        ``conf_form``: also the confidence, as :meth:`predict` (inf before any learning)."""
        conf_code(return_conf, conf_form)
        return self._one_prediction(x, return_conf, conf_form=conf_form)

    def _one_prediction(self, x: Any, spread: bool, **kw: Any) -> Any:
        """predict_one: 0.0 (and an infinite spread) before any learning, else
        ``predict`` of the one row (``spread``: its second argument, the confidence or
        standard deviation flag; ``kw`` passed on), a float per value for one output."""
        if not hasattr(self, "model_"):
            return (0.0, float("inf")) if spread else 0.0
        got = self.predict(self._one(x), spread, **kw)
        return tuple(_scalar(a[0]) for a in got) if spread else _scalar(got[0])

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        return tags


_COMMON_DOC = """
    Parameters are those of :class:`rlwpr.LWPR` (the README's parameter guide), plus
    ``n_epochs`` (passes over the data in ``fit``) and ``random_state`` (seed of
    the presentation order). ``init_D="auto"`` (default here) sets one RF to
    about half the spread of the data in every direction, scaled for the input
    dimension; norm_in/norm_out default to the data's standard deviations.
"""


class LWPRRegressor(_RegressorBase):
    __doc__ = "scikit-learn estimator for :class:`rlwpr.LWPR`." + _COMMON_DOC
    _model_class = LWPR

    def __init__(self, init_D: Any = "auto", init_alpha: float = 50.0, penalty: float = 1e-6,
                 w_gen: float = 0.1, w_prune: float = 1.0, add_threshold: float = 0.5,
                 diag_only: bool = True, update_D: bool = True, meta: bool = False,
                 meta_rate: float = 250.0, init_lambda: float = 0.999,
                 final_lambda: float = 0.99999, tau_lambda: float = 0.9999,
                 kernel: str = "gaussian", max_rfs: int | None = None, norm_in: Any = None,
                 norm_out: Any = None, n_epochs: int = 5, random_state: int | None = 0) -> None:
        _store_params(self, locals())


class RFWRRegressor(_RegressorBase):
    __doc__ = ("scikit-learn estimator for :class:`rlwpr.RFWR`; ``init_P`` as there."
               + _COMMON_DOC)
    _model_class = RFWR

    def __init__(self, init_D: Any = "auto", init_alpha: float = 50.0, penalty: float = 1e-6,
                 w_gen: float = 0.1, w_prune: float = 1.0, add_threshold: float = 0.5,
                 diag_only: bool = True, update_D: bool = True, meta: bool = False,
                 meta_rate: float = 250.0, init_lambda: float = 0.999,
                 final_lambda: float = 0.99999, tau_lambda: float = 0.9999,
                 kernel: str = "gaussian", max_rfs: int | None = None, norm_in: Any = None,
                 norm_out: Any = None, init_P: float = 1e4, n_epochs: int = 5,
                 random_state: int | None = 0) -> None:
        _store_params(self, locals())


class RLWPRRegressor(_RegressorBase):
    """scikit-learn-style estimator for :class:`rlwpr.RLWPR`, sequence-aware.

    ``fit(X, y, groups=None)``: rows in time order; ``groups`` (one id per row)
    cuts them into trajectories (default: one trajectory). ``predict(X,
    groups=None)`` predicts every trajectory from a reset state. Recurrent
    parameters as in :class:`rlwpr.RLWPR`.
    """

    _model_class = RLWPR

    def __init__(self, init_D: Any = "auto", init_alpha: float = 50.0, penalty: float = 1e-6,
                 w_gen: float = 0.1, w_prune: float = 1.0, add_threshold: float = 0.5,
                 diag_only: bool = True, update_D: bool = True, meta: bool = False,
                 meta_rate: float = 250.0, init_lambda: float = 0.999,
                 final_lambda: float = 0.99999, tau_lambda: float = 0.9999,
                 kernel: str = "gaussian", max_rfs: int | None = None, norm_in: Any = None,
                 norm_out: Any = None, order: int = 1, recurrence: str = "local",
                 lambda_rec: float = 0.999, alpha_reg: float = 0.1, p0: float = 100.0,
                 teacher_forcing: bool = False, norm_warmup: int = 1000, n_epochs: int = 5,
                 random_state: int | None = 0) -> None:
        _store_params(self, locals())

    def fit(self, X: ArrayLike, y: ArrayLike, groups: ArrayLike | None = None
            ) -> RLWPRRegressor:
        X, y = _validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        Y = self._check_y(y)
        self._y_1d = np.ndim(y) == 1
        g = np.zeros(X.shape[0]) if groups is None else np.asarray(groups)
        self.model_ = self._new_model(X, Y.shape[1])
        self.model_.fit(split_sequences(X, Y, g), epochs=self.n_epochs,
                        seed=self.random_state)
        self.new_trajectory()
        return self

    def partial_fit(self, X: ArrayLike, y: ArrayLike) -> RLWPRRegressor:
        raise NotImplementedError("RLWPRRegressor learns whole trajectories: use fit(X, y, groups)"
                                  " or the RLWPR model's update()/learn_sequence()")

    def predict(self, X: ArrayLike, groups: ArrayLike | None = None, return_conf: bool = False,
                *, conf_form: str = "c") -> Any:
        """Predict every trajectory of X (cut by ``groups``) from a reset state. Ends a
        stream of ``learn_one``/``predict_one``: the next one starts a new trajectory.
        ``return_conf``, ``conf_form``: also the confidence, as
        :meth:`rlwpr.RLWPR.predict_sequence`."""
        conf_code(return_conf, conf_form)  # a bad form raises before anything changes
        check_is_fitted(self, "model_")
        X = _validate_data(self, X, reset=False, dtype=np.float64)
        g = np.zeros(X.shape[0]) if groups is None else np.asarray(groups)
        parts = [self.model_.predict_sequence(Xs, return_conf=return_conf, conf_form=conf_form)
                 for Xs, _ in split_sequences(X, X, g)]
        self._pending_ = None
        self._stream_reset_ = True
        if return_conf:
            return self._squeeze((np.concatenate([p[0] for p in parts]),
                                  np.concatenate([p[1] for p in parts])))
        return self._squeeze(np.concatenate(parts))

    # ---- River-style streaming: one trajectory, one call per time step ----
    def new_trajectory(self) -> RLWPRRegressor:
        """Start a new trajectory of the stream (previous outputs 0, as after ``reset``)."""
        self._pending_ = None
        self._stream_reset_ = True
        return self

    def _stream_step(self, x: np.ndarray | None) -> None:
        """Before a new step: reset if a trajectory starts, and commit a step that was
        predicted but not learned (it advances time with its own prediction fed back, as
        free-running prediction does). ``x``: the sample ``learn_one`` is about to learn;
        if it is the one just predicted, that step is not committed but learned."""
        if getattr(self, "_stream_reset_", True):
            self.model_.reset()
            self._stream_reset_ = False
            self._pending_ = None
        pending = getattr(self, "_pending_", None)
        if pending is not None and not (x is not None and np.array_equal(pending, x)):
            self.model_.predict_one(pending, advance=True)
            self._pending_ = None

    def learn_one(self, x: Mapping[Any, float] | Sequence[float], y: float | Sequence[float]
                  ) -> RLWPRRegressor:
        """Learn the next time step of the stream (River's API) and advance time; after
        ``predict_one(x)`` with the same x, learns that step. The first call creates the
        model (``norm_in``/``norm_out`` as given, else estimated over the first
        ``norm_warmup`` samples, :meth:`rlwpr.RLWPR.update`)."""
        xv = self._one(x)
        yv = np.atleast_1d(np.asarray(y, dtype=float)).reshape(1, -1)
        if not hasattr(self, "model_"):
            xv = _validate_data(self, xv, reset=True, dtype=np.float64)
            self._y_1d = np.ndim(y) == 0
            self.model_ = self._new_model(xv, yv.shape[1])
            self._stream_reset_ = True
        else:
            xv = _validate_data(self, xv, reset=False, dtype=np.float64)
            if yv.shape[1] != self.model_.n_out:
                raise ValueError(f"y has {yv.shape[1]} outputs, the model has "
                                 f"{self.model_.n_out}")
        self._stream_step(xv[0])
        self.model_.update(xv[0], yv[0])  # validates; leaves the model as it was on bad input
        self._pending_ = None
        return self

    def predict_one(self, x: Mapping[Any, float] | Sequence[float], return_conf: bool = False,
                    *, conf_form: str = "c") -> Any:
        """Predict the next time step of the stream (River's API) without learning; 0.0
        before any learning. Consecutive calls walk along the trajectory, feeding each
        prediction back as the network's previous output (free-running).
        ``return_conf``, ``conf_form``: also the confidence, as
        :meth:`rlwpr.RLWPR.predict_one` (inf before any learning)."""
        conf_code(return_conf, conf_form)  # before the stream moves on
        if not hasattr(self, "model_"):
            return (0.0, float("inf")) if return_conf else 0.0
        xv = _validate_data(self, self._one(x), reset=False, dtype=np.float64)[0]
        self._stream_step(None)
        got = self.model_.predict_one(xv, advance=False, return_conf=return_conf,
                                      conf_form=conf_form)
        self._pending_ = xv.copy()
        one = (lambda p: float(p[0])) if self._y_1d else np.array
        return tuple(one(a) for a in got) if return_conf else one(got)

class SSGPRRegressor(_RegressorBase):
    """scikit-learn estimator for :class:`rlwpr.SSGPR` (incremental sparse-spectrum GP).

    Parameters: ``n_features``, ``forgetting`` as in :class:`rlwpr.SSGPR`;
    ``length_scales``, ``signal_var``, ``noise_var`` are the starting values
    (``length_scales="auto"``: the std of each input); ``optimize`` (default
    True) fits them first by the marginal likelihood of an exact GP on at
    most ``n_subsample`` rows of the data given to ``fit`` (or to the first
    ``partial_fit``); ``per_output`` gives every output its own length-scales
    and features; ``normalize_y`` centres and scales the targets by the
    (first) training data; ``random_state`` seeds the frequencies and the
    subsample. ``fit`` is one pass over the data in the given order.
    ``linear``: linear features [x; 1] besides the random ones (SSGPR's
    ``linear``); ``holdout`` > 0 (with ``optimize``): then choose the
    length-scale factor and the noise ratio for the finite model on held-out
    contiguous blocks of 300 rows (``SSGPR.fit_hyperparameters``; needs ≥ 600
    rows in time order).
    """

    def __init__(self, n_features: int = 100, length_scales: Any = "auto",
                 signal_var: float = 1.0, noise_var: float = 0.01, forgetting: float = 1.0,
                 optimize: bool = True, n_subsample: int = 300, per_output: bool = False,
                 normalize_y: bool = True, random_state: int | None = 0,
                 linear: bool = False, holdout: float = 0.0) -> None:
        _store_params(self, locals())

    def _new_ssgpr(self, X: np.ndarray, Y: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray]:
        """A new SSGPR that has learned (X, Y) (hyper-parameters fitted first if
        ``optimize``), with the target mean and scale it learned them with; nothing is
        stored on the estimator, so a failure leaves it as it was."""
        from .ssgpr import SSGPR

        n_out = Y.shape[1]
        if self.normalize_y:
            mean, s = Y.mean(axis=0), Y.std(axis=0)
            scale = np.where(s > 1e-12, s, 1.0)
        else:
            mean, scale = np.zeros(n_out), np.ones(n_out)
        ell = self.length_scales
        if isinstance(ell, str):
            if ell != "auto":
                raise ValueError(f"length_scales must be a number, an array or 'auto', "
                                 f"got {ell!r}")
            s = X.std(axis=0) if X.shape[0] > 1 else np.ones(X.shape[1])
            ell = np.where(s > 1e-12, s, 1.0)
        ell = np.broadcast_to(np.asarray(ell, dtype=float), (X.shape[1],)).copy() \
            if np.ndim(ell) <= 1 else np.asarray(ell, dtype=float)
        if self.per_output and ell.ndim == 1:
            ell = np.tile(ell, (n_out, 1))
        seed = 0 if self.random_state is None else int(self.random_state)
        model = SSGPR(X.shape[1], n_out, n_features=self.n_features, length_scales=ell,
                      signal_var=self.signal_var, noise_var=self.noise_var,
                      forgetting=self.forgetting, linear=self.linear, seed=seed)
        if self.optimize and X.shape[0] >= 2:
            model.fit_hyperparameters(X, (Y - mean) / scale, n_subsample=self.n_subsample,
                                      seed=seed, holdout=self.holdout)
        model.partial_fit(X, (Y - mean) / scale)
        return model, mean, scale

    def _scale(self, Y: np.ndarray) -> np.ndarray:
        return (Y - self.y_mean_) / self.y_scale_

    def fit(self, X: ArrayLike, y: ArrayLike) -> SSGPRRegressor:
        """Fit the hyper-parameters (if ``optimize``), then learn (X, y) in one pass."""
        X, y = _validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        Y = self._check_y(y)
        model, mean, scale = self._new_ssgpr(X, Y)
        # only a fit that succeeded replaces the model and its target scaling
        self._y_1d = np.ndim(y) == 1
        self.model_, self.y_mean_, self.y_scale_ = model, mean, scale
        return self

    def partial_fit(self, X: ArrayLike, y: ArrayLike) -> SSGPRRegressor:
        """Learn (X, y) in order; the first call also fits the hyper-parameters."""
        first, X, y, Y = self._partial_data(X, y)
        if first:
            model, mean, scale = self._new_ssgpr(X, Y)  # learns (X, y) too
            self._y_1d = np.ndim(y) == 1
            self.model_, self.y_mean_, self.y_scale_ = model, mean, scale
            return self
        if Y.shape[1] != self.model_.n_out:
            raise ValueError(f"y has {Y.shape[1]} outputs, the model has {self.model_.n_out}")
        self.model_.partial_fit(X, self._scale(Y))  # validates; unchanged on bad input
        return self

    def predict(self, X: ArrayLike, return_std: bool = False) -> Any:
        """Posterior mean (N,) or (N, n_out); with ``return_std`` also the predictive std."""
        check_is_fitted(self, "model_")
        X = _validate_data(self, X, reset=False, dtype=np.float64)
        if return_std:
            mean, var = self.model_.predict(X, return_var=True)
            std = np.sqrt(var) * self.y_scale_
        else:
            mean = self.model_.predict(X)
        mean = mean * self.y_scale_ + self.y_mean_
        if self._y_1d:
            mean = mean[:, 0]
            if return_std:
                std = std[:, 0]
        return (mean, std) if return_std else mean

    def predict_one(self, x: Mapping[Any, float] | Sequence[float], return_std: bool = False
                    ) -> Any:
        """Predict one sample (River's API); 0.0 before any learning. ``return_std``: also
        the predictive standard deviation, as :meth:`predict` (inf before any learning)."""
        return self._one_prediction(x, return_std)


class SemiparametricRegressor(RegressorMixin, BaseEstimator):
    """scikit-learn estimator around :class:`rlwpr.SemiparametricDynamics`.

    X is (N, 3n) = (q, q̇, q̈) [rad, rad/s, rad/s²], y is (N, n) joint torques [N m] of the
    robot of ``urdf`` (a file path; ``joints``/``lock`` as in
    :func:`rlwpr.robots.from_urdf`). ``fit`` learns ``n_epochs`` shuffled passes
    (``random_state``) by the model's ``update``; ``partial_fit`` one pass in order;
    ``learn_one``/``predict_one`` River-style. Its input width is fixed by the URDF, so it
    is not run through the whole of ``check_estimator`` (which feeds arbitrary widths),
    only through its checks of the parameter conventions (``tests/test_sklearn_wrappers.py``).

    Every other parameter is the model's, with its default and meaning
    (:class:`rlwpr.SemiparametricDynamics`; checked there, when ``fit`` builds the model):
    ``residual``, ``residual_params``, ``friction``, ``armature``, ``gravity``,
    ``forgetting``, ``prior_std``, ``prior_floor``, ``coulomb_smoothing`` [rad/s],
    ``coulomb_shape``, ``consistent``, ``order``, ``torque_scale`` [N m], and the three
    that decide what the residual learner sees and when:

    * ``residual_inputs``: ``"q,qd,qdd"`` (default, 3n inputs), ``"q,qd"`` (2n) or
      ``"q"`` (n): the parts of x the residual learner takes; fewer inputs, fewer
      receptive fields to fill, for an error that depends on the configuration alone
      (e.g. a gravity or cable-drag term);
    * ``residual_start``: number of updates [samples] of the parameters alone before the
      residual learner starts learning, so that it does not learn the transient errors
      of parameters that are still converging (0: from the first sample);
    * ``residual_outside``: the residual part outside the box of the inputs it has
      learned from: ``"fade"`` (default; weighted by exp(−½‖d‖²), d the distance outside
      in quarters of the box's width, so that far from the data the model is the
      physics alone), ``"clip"`` (its value at the nearest point of the box) or
      ``"extrapolate"`` (the learner's own).
    """

    def __init__(self, urdf: str | None = None, joints: Sequence[str] | None = None,
                 lock: Any = None, residual: str = "lwpr",
                 residual_params: Mapping[str, Any] | None = None,
                 friction: Sequence[str] = ("viscous", "coulomb", "coulomb_even", "offset"),
                 armature: bool = True, gravity: bool = True, forgetting: float = 0.9999,
                 prior_std: float = 0.5, prior_floor: Mapping[str, float] | None = None,
                 coulomb_smoothing: float = 0.01, coulomb_shape: str = "ramp",
                 consistent: bool = False, order: str = "residual_first",
                 torque_scale: Any = None, residual_inputs: str = "q,qd,qdd",
                 residual_start: int = 0, residual_outside: str = "fade", n_epochs: int = 1,
                 random_state: int = 0) -> None:
        _store_params(self, locals())

    def _new_model(self) -> Any:
        from .semiparametric import SemiparametricDynamics

        if self.urdf is None:
            raise ValueError("urdf (a URDF file path) is required")
        kw = {k: v for k, v in self.get_params(deep=False).items()
              if k not in ("urdf", "n_epochs", "random_state")}
        return SemiparametricDynamics(self.urdf, **kw)

    def fit(self, X: ArrayLike, y: ArrayLike, groups: ArrayLike | None = None
            ) -> SemiparametricRegressor:
        """Learn from (X, y): ``n_epochs`` shuffled passes. ``groups`` (N,): trajectory
        ids, as :meth:`rlwpr.SemiparametricDynamics.fit` (needed with a recurrent
        residual, ``residual="rlwpr"``: whole trajectories are shuffled, each learned in
        time order)."""
        X, y = _validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        model = self._new_model()
        model.fit(X, np.asarray(y, dtype=float).reshape(X.shape[0], -1),
                  epochs=self.n_epochs, shuffle=True, seed=self.random_state, groups=groups)
        self.model_ = model
        return self

    def partial_fit(self, X: ArrayLike, y: ArrayLike) -> SemiparametricRegressor:
        """One pass over (X, y) in the given order; creates the model on the first call."""
        first = not hasattr(self, "model_")
        X, y = _validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64,
                              reset=first)
        model = self._new_model() if first else self.model_
        model.fit(X, np.asarray(y, dtype=float).reshape(X.shape[0], -1))
        self.model_ = model
        return self

    def predict(self, X: ArrayLike, return_conf: bool = False, *, conf_form: str = "c"
                ) -> Any:
        """Predicted torques (N, n) [N m]; ``return_conf``, ``conf_form``: also the
        one-sigma confidence (N, n), as :meth:`rlwpr.SemiparametricDynamics.predict`."""
        conf_code(return_conf, conf_form)
        check_is_fitted(self, "model_")
        X = _validate_data(self, X, reset=False, dtype=np.float64)
        return self.model_.predict(X, return_conf=return_conf, conf_form=conf_form)

    def learn_one(self, x: Sequence[float], y: Sequence[float]) -> SemiparametricRegressor:
        """Learn one sample (River's API)."""
        return self.partial_fit(np.asarray(x, dtype=float).reshape(1, -1),
                                np.asarray(y, dtype=float).reshape(1, -1))

    def predict_one(self, x: Sequence[float], return_conf: bool = False, *,
                    conf_form: str = "c") -> Any:
        """Predict one sample (River's API): the model's ``predict`` of one x (3n,), so
        that with a recurrent residual (RLWPR) it is the step the next ``learn_one``
        learns, not a trajectory of one step from a reset state. ``return_conf``,
        ``conf_form``: as :meth:`predict`."""
        conf_code(return_conf, conf_form)
        check_is_fitted(self, "model_")
        xv = _validate_data(self, np.asarray(x, dtype=float).reshape(1, -1), reset=False,
                            dtype=np.float64)[0]
        return self.model_.predict(xv, return_conf=return_conf, conf_form=conf_form)

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        return tags
