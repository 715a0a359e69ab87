"""Expert knowledge in: build or seed a network from TSK rules (tsk.md, last point).

:func:`from_rules` turns rules — centres, widths σ, linear consequents (and
recurrent coefficients), from a person, another tool, a ``.fis`` file
(:func:`rlwpr.fuzzy.from_fis`) or ``model.rules()`` — into receptive fields,
so that the network predicts exactly what the TSK system of those rules
predicts, before it has seen any data; learning then goes on with
``update``/``fit``. Each rule is worth ``strength`` pseudo-samples: the prior
is as strong as that many data of full weight spread over the RF with the
rule's own variance σ² along each input.

What is written, per rule (all in the network's normalised units: inputs
divided by norm_in, outputs by norm_out):

* centre c, distance metric D = diag(1/σ²), M = sqrt(D) (so the RF activation
  is the rule's firing strength), init_alpha as for a new RF;
* PLS (LWPR, RLWPR): mean_x = c, var_x = σ², beta0 = a0 + aᵀc (the local
  model's value at its centre), first projection u_1 = p_1 = a/|a| with
  beta_1 = |a|; for n > 1 a second projection orthogonal to it with beta 0
  (R = 2, as a new RF); statistics consistent with ``strength`` pseudo-samples
  S = strength: SSs2_i = S·u_iᵀ diag(σ²) u_i, SSYres = beta·SSs2, SSXres =
  p·SSs2, SXresYres = beta·SSs2·u, sum_w = n_data = S, the forgetting rate
  as after S updates (λ = λ_f − (λ_f − λ_0)·τ^S), confidence statistic = R;
* RLS (RFWR, RLWPR with local_model="rls"): the coefficients on [x − c; 1]
  are (a, a0 + aᵀc), and P the posterior of the ridge prior init_P·I after S
  pseudo-samples with covariance diag(σ², 1): P = diag(1/(1/init_P + S·σ_i²),
  1/(1/init_P + S)); sum_w = n_data = S;
* recurrence (RLWPR): β_rec as given with the RF's recurrence gate open, the
  mean and input regression of the recurrent input μ_ρ = Γ = 0, so that the
  network's consequent f(x) + β_recᵀ(ρ − μ_ρ − Γs) is the rule's uncentred one
  (f the static part a0raw + aᵀx); P_rec = I/(1/p0 + S) (a recurrent input of
  the power of the output's normalisation scale); rho = 0. Learning then
  re-estimates μ_ρ, Γ and the gate from data;
* the rule's mse (if known) as S·mse expected-error statistics; trustworthy
  (needs S > 2n: ValueError otherwise).

Normalisation of a new network: ``norm_in`` / ``norm_out`` from ``params`` if
given (recommended: the data's standard deviations, as ``fit`` would choose),
else the spread of the rules themselves (std of the mixture of the rules'
memberships per input; of the rules' outputs), fixed so that a later ``fit``
does not re-estimate them under the seeded state. ``init_D`` defaults to the
median of the rules' metrics, so that RFs created later are as wide as the
given rules. Do not call ``set_normalisation`` after seeding.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .. import _kernels as K
from .. import _layout as L
from .._kernels import M_MAX, VALUE_MAX
from .._text import with_article
from ..network import NETWORK_CLASSES, Network
from .rules import KINDS, Array, RuleBase

_RULE_KEYS = {"centre": "centre", "center": "centre", "sigma": "sigma", "width": "sigma",
              "slope": "slope", "intercept": "intercept", "beta_rec": "beta_rec",
              "beta0": "beta0", "mse": "mse", "n_data": "n_data"}


def _as_rule_bases(rules: Any) -> list[RuleBase]:
    """RuleBase | mapping of arrays | sequence of per-rule mappings | sequence of RuleBase."""
    if isinstance(rules, RuleBase):
        return [rules]
    if isinstance(rules, str | bytes):
        raise TypeError("rules must be a RuleBase, a mapping or a list of rules; for .fis text "
                        "use rlwpr.fuzzy.from_fis(text) first")
    if isinstance(rules, Mapping):
        return [_from_mapping(rules)]
    if isinstance(rules, Sequence) and rules:
        if all(isinstance(r, RuleBase) for r in rules):
            return list(rules)
        if all(isinstance(r, Mapping) for r in rules):
            keys = set().union(*(set(r) for r in rules))
            bad = sorted(k for k in keys if k not in _RULE_KEYS)
            if bad:
                raise TypeError(f"unknown rule key(s): {', '.join(bad)}; known: "
                                f"{', '.join(sorted(_RULE_KEYS))}")
            stacked: dict[str, Any] = {}
            for key in keys:
                vals = [r.get(key) for r in rules]
                if any(v is None for v in vals):
                    if _RULE_KEYS[key] in ("centre", "sigma"):
                        raise ValueError(f"every rule needs {key!r}")
                    continue
                stacked[key] = [np.atleast_1d(np.asarray(v, dtype=float))
                                if _RULE_KEYS[key] in ("centre", "sigma", "slope", "beta_rec")
                                else v for v in vals]
            return [_from_mapping(stacked)]
    raise TypeError("rules must be a RuleBase, a mapping of arrays (centre, sigma, slope, "
                    "intercept[, beta_rec]), a non-empty list of per-rule mappings, or a list "
                    "of RuleBase (one per output)")


def _from_mapping(d: Mapping[str, Any]) -> RuleBase:
    bad = sorted(k for k in d if k not in _RULE_KEYS)
    if bad:
        raise TypeError(f"unknown rule key(s): {', '.join(bad)}; known: "
                        f"{', '.join(sorted(_RULE_KEYS))}")
    kw = {_RULE_KEYS[k]: v for k, v in d.items()}
    if "centre" not in kw or "sigma" not in kw:
        raise ValueError("rules need 'centre' and 'sigma'")
    c = np.asarray(kw["centre"], dtype=float)
    if c.ndim == 1:
        c = c.reshape(-1, 1)
    kw["centre"] = c
    K, n = c.shape if c.ndim == 2 else (0, 0)
    kw.setdefault("slope", np.zeros((K, n)))
    kw.setdefault("intercept", np.zeros(K))
    if "beta_rec" in kw:
        kw["kind"] = "RLWPR"
    return RuleBase(**kw)


def _rule_spread(rbs: Sequence[RuleBase], n: int) -> tuple[Array, Array]:
    """Default norm_in (n,) and norm_out (n_out,) from the rules themselves."""
    c = np.concatenate([rb.centre for rb in rbs])
    s = np.concatenate([rb.sigma for rb in rbs])
    sd_in = np.sqrt(c.var(axis=0) + (s ** 2).mean(axis=0)) if c.size else np.ones(n)
    sd_in = np.where(sd_in > 1e-12, sd_in, 1.0)
    sd_out = []
    for rb in rbs:
        if rb.n_rules == 0:
            sd_out.append(1.0)
            continue
        yc = rb.intercept_raw + np.einsum("ki,ki->k", rb.slope, rb.centre)
        v = math.sqrt(float(yc.var() + (np.einsum("ki,ki->k", rb.slope, rb.sigma) ** 2).mean()))
        sd_out.append(v if v > 1e-12 else 1.0)
    return sd_in, np.asarray(sd_out)


def from_rules(rules: Any, n_in: int | None = None, kind: str | None = None,
               strength: float = 50.0, *, model: Network | None = None, output: int = 0,
               replace: bool = False, **params: Any) -> Network:
    """Build a network from TSK rules, or seed an existing one (``model=``).

    rules: a :class:`RuleBase` (e.g. ``model.rules()`` or ``from_fis(text)``);
    a mapping of arrays ``centre`` (K, n), ``sigma`` (K, n), ``slope`` (K, n),
    ``intercept`` (K,) [, ``beta_rec`` (K, m), ``mse`` (K,)]; a list of per-rule
    mappings with the same keys; or a list of RuleBase, one per output.
    Centres, widths and consequents are in user units.

    kind: "LWPR" | "RFWR" | "RLWPR" (default: the RuleBase's kind, else LWPR);
    strength: pseudo-samples per rule (> 2·n_in, so that the rules are
    trustworthy at once); params: the network's constructor parameters.

    With ``model=``: adds the rules to output ``output`` (or to every output,
    given one RuleBase per output), after removing its RFs if ``replace``;
    kind/params must then be left out. Returns the network.
    """
    rbs = _as_rule_bases(rules)
    n = rbs[0].n_in
    if any(rb.n_in != n for rb in rbs):
        raise ValueError("all rule bases must have the same number of inputs")
    if n_in is not None and n_in != n:
        raise ValueError(f"n_in={n_in} but the rules have {n} inputs")
    if isinstance(strength, bool) or not isinstance(strength, numbers.Real) \
            or not math.isfinite(strength) or strength <= 2 * n:
        raise ValueError(f"strength must be a finite number > 2·n_in = {2 * n} (pseudo-samples "
                         f"per rule; the network trusts an RF after more than 2n data), got "
                         f"{strength!r}")
    classes = {k: NETWORK_CLASSES[k] for k in KINDS}
    if model is not None:
        if params:
            raise TypeError(f"with model= the parameters are the model's; unexpected: "
                            f"{', '.join(sorted(params))}")
        if not isinstance(model, Network):
            raise TypeError(f"model must be a network, got {type(model).__name__}")
        if kind is not None and not isinstance(model, classes.get(kind, ())):  # type: ignore[arg-type]
            raise ValueError(f"kind={kind!r} but the model is {with_article(type(model).__name__)}")
        if model.n_in != n:
            raise ValueError(f"the rules have {n} inputs, the model {model.n_in}")
        if len(rbs) == 1:
            targets = [model._check_output(output)]
        elif len(rbs) == model.n_out:
            targets = list(range(model.n_out))
        else:
            raise ValueError(f"{len(rbs)} rule bases for a model with {model.n_out} outputs")
        with model._writer:  # all or nothing: a failing call leaves the model as it was
            snap = _snapshot(model)
            try:
                _fix_normalisation(model, rbs, targets)
                for j, rb in zip(targets, rbs, strict=True):
                    _write_rules(model, j, rb, float(strength), replace)
            except BaseException:
                model.__dict__.update(snap)
                raise
        return model
    if kind is None:
        kind = rbs[0].kind
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    p = dict(params)
    kernels = {rb.kernel for rb in rbs}
    if len(kernels) > 1:
        raise ValueError("the rule bases mix kernels")
    p.setdefault("kernel", rbs[0].kernel)
    if kind == "RLWPR":
        m = max(rb.order for rb in rbs)
        if m > 0:
            if "order" in p and p["order"] != m:
                raise ValueError(f"order={p['order']} but the rules have {m} recurrent "
                                 "coefficients")
            p["order"] = m
        rec = {rb.recurrence for rb in rbs if rb.recurrence is not None}
        if len(rec) == 1:
            p.setdefault("recurrence", rec.pop())
        if rbs[0].is_recurrent:
            p.setdefault("w_own_history", rbs[0].w_own_history)
    sd_in, sd_out = _rule_spread(rbs, n)
    p.setdefault("norm_in", sd_in.tolist())
    p.setdefault("norm_out", sd_out.tolist())
    if "init_D" not in p:
        ni = np.broadcast_to(np.asarray(p["norm_in"], dtype=float), (n,))
        sig = np.concatenate([rb.sigma for rb in rbs]) / ni
        p["init_D"] = np.diag(np.median(1.0 / sig ** 2, axis=0)) if sig.size else 25.0
    net = classes[kind](n, len(rbs), **p)
    for j, rb in enumerate(rbs):
        _write_rules(net, j, rb, float(strength), replace=False)
    return net


def _snapshot(model: Network) -> dict[str, Any]:
    """Copies of everything _fix_normalisation and _write_rules may change."""
    return {"_F": model._F.copy(), "_G": model._G.copy(), "_S": model._S.copy(),
            "_prm": model._prm.copy(), "_ws": model._ws, "_params": dict(model._params),
            "_norm_auto": model._norm_auto}


def _fix_normalisation(model: Network, rbs: Sequence[RuleBase], targets: list[int]) -> None:
    """Freeze the normalisation of a model that would estimate it at its first fit."""
    if model.n_data > 0 or not any(model._norm_auto):
        return
    auto_in, auto_out = model._norm_auto
    empty = sum(model.num_rfs) == 0
    sd_in, sd_out = _rule_spread(rbs, model.n_in)
    ni = sd_in if (auto_in and empty) else model.norm_in
    no = model.norm_out
    if auto_out and empty:
        no = no.copy()
        for j, v in zip(targets, sd_out, strict=True):
            no[j] = v
    model.set_normalisation(norm_in=ni, norm_out=no)


def _write_rules(model: Network, j: int, rb: RuleBase, strength: float, replace: bool) -> None:
    """Write the rules of ``rb`` as RFs of output j: every direct state write of this
    package is here (layout of :mod:`rlwpr._layout`; see the module docstring)."""
    n, lay, prm = model.n_in, model._lay, model._prm
    m = int(lay[L.L_M])
    lm = int(lay[L.L_LM])
    kernel = model.params["kernel"]
    if rb.kernel != kernel:
        raise ValueError(f"the rules use the {rb.kernel} kernel, the model the {kernel} kernel")
    assert rb.beta_rec is not None
    brec = rb.beta_rec
    if m == 0 and brec.size and np.any(brec != 0.0):
        raise ValueError("the rules have recurrent terms; "
                         f"{with_article(type(model).__name__)} cannot hold them "
                         "(use kind='RLWPR')")
    if rb.order > m > 0:
        raise ValueError(f"the rules have order {rb.order}, the model order {m}")
    B = np.zeros((rb.n_rules, m))
    if m:
        B[:, :rb.order] = brec
        gmax = prm[L.P_REC_GAIN_MAX]
        tot = np.abs(B).sum(axis=1)
        if gmax > 0 and np.any(tot > gmax):
            raise ValueError(f"a rule has Σ|β_rec| = {tot.max():.4g} > gain_max = {gmax}: the "
                             "network would rescale it at its first update")
    cap_rfs = prm[L.P_MAX_RFS]
    start = 0 if replace else model.num_rfs[j]
    total = start + rb.n_rules
    if cap_rfs > 0 and total > cap_rfs:
        raise ValueError(f"{total} RFs would exceed max_rfs={int(cap_rfs)}")
    model._ensure_capacity(total)
    ni, no = model.norm_in, float(model.norm_out[j])
    s_all = rb.sigma / ni
    narrow = s_all < 1.0 / M_MAX
    if narrow.any():
        r, i = (int(v) for v in np.argwhere(narrow)[0])
        raise ValueError(f"rule {r}: the width of input {i + 1} is {rb.sigma[r, i]:.3g}, "
                         f"{s_all[r, i]:.3g} in normalised units: narrower than the network "
                         f"holds ({1.0 / M_MAX:g})")
    if not np.all(np.abs(rb.centre / ni) <= VALUE_MAX):
        raise ValueError(f"a rule centre is beyond {VALUE_MAX:g} normalised units")
    icpt_raw = rb.intercept_raw  # once: the property computes the whole array
    alpha = prm[L.prm_slice("init_alpha", n, model.n_out)]
    tau, lam0, lamf = prm[L.P_TAU_LAMBDA], prm[L.P_INIT_LAMBDA], prm[L.P_FINAL_LAMBDA]
    lam = lamf - (lamf - lam0) * tau ** strength
    S = strength
    off = {s: int(lay[s]) for s in range(L.N_LAYOUT)}

    def put(row: Array, slot: int, values: Any) -> None:
        v = np.asarray(values, dtype=np.float64).ravel()
        row[off[slot]:off[slot] + v.size] = v

    if replace:
        model._F[j, :] = 0.0
        model._G[j, :] = 0.0
    for r in range(rb.n_rules):
        c_n = rb.centre[r] / ni
        s_n = rb.sigma[r] / ni
        d_n = 1.0 / s_n ** 2
        a_n = rb.slope[r] * ni / no
        a = rb.slope[r]
        ac = float(a @ rb.centre[r])
        # the network's consequent is f(x) + β_recᵀ(ρ − μ_ρ − Γs): with μ_ρ = Γ = 0 and the
        # gate open, f is the rule's static part a0raw + aᵀx (beta0: its value at c)
        beta0_n = (float(icpt_raw[r]) + ac) / no
        mse_n = float(rb.mse[r]) / no ** 2
        k = start + r
        R = 2 if n > 1 else 1
        # the one RF constructor of the update rule: centre, metric, initial statistics;
        # then the rule's pseudo-sample statistics over the learned fields
        K.new_rf(model._F, model._G, model._S, lay, prm, j, k, c_n, beta0_n,
                 np.diag(np.sqrt(d_n)).ravel(), np.diag(d_n).ravel(), alpha, R)
        row = model._F[j, k]
        row[L.F_TRUST] = 1.0
        if lm == L.LM_PLS:
            na = float(np.linalg.norm(a_n))
            U = np.zeros((n, n))
            U[0] = a_n / na if na > 0 else np.eye(n)[0]
            if R == 2:
                e = np.eye(n)[int(np.argmin(np.abs(U[0])))]
                u2 = e - (e @ U[0]) * U[0]
                U[1] = u2 / np.linalg.norm(u2)
            beta = np.zeros(n)
            beta[0] = na
            ss2 = np.full(n, prm[L.P_INIT_S2])
            ss2[:R] = S * np.maximum(np.einsum("ia,a->i", U[:R] ** 2, s_n ** 2), 1e-12)
            sw = np.full(n, 1e-10)
            sw[:R] = S
            lamv = np.full(n, lam0)
            lamv[:R] = lam
            ecv = np.zeros(n)
            ecv[:R] = mse_n * S
            put(row, L.L_MEAN_X, c_n)
            put(row, L.L_VAR_X, s_n ** 2)
            put(row, L.L_U, U)
            put(row, L.L_P, U)
            put(row, L.L_BETA, beta)
            put(row, L.L_SSS2, ss2)
            put(row, L.L_SSYRES, beta * ss2)
            put(row, L.L_SSX, U * ss2[:, None])
            put(row, L.L_SXY, U * (beta * ss2)[:, None])
            put(row, L.L_SUM_W, sw)
            put(row, L.L_N_DATA, sw)
            put(row, L.L_LAMBDA, lamv)
            put(row, L.L_SUM_ECV2, ecv)
            row[L.F_SSP] = R
        else:
            p0 = prm[L.P_RLS_P0]
            put(row, L.L_PF, np.diag(1.0 / (1.0 / p0 + S * np.append(s_n ** 2, 1.0))))
            put(row, L.L_BF, np.append(a_n, beta0_n))
            row[off[L.L_SUM_W]] = S
            row[off[L.L_N_DATA]] = S
            row[off[L.L_LAMBDA]] = lam
            row[off[L.L_SUM_ECV2]] = mse_n * S
            row[L.F_SSP] = n + 1.0
        row[L.F_SUM_E2] = mse_n * S
        if m:
            put(row, L.L_BREC, B[r])
            row[L.F_GATE] = 1.0
            put(row, L.L_PREC, np.eye(m) / (1.0 / prm[L.P_P0_REC] + S))
    if not (np.isfinite(model._F[j, start:total]).all()
            and np.isfinite(model._G[j, start:total]).all()):
        raise ValueError("the rules give a non-finite network state (consequents or widths "
                         "too large or too small for float64)")
    model._S[j, L.S_NUM_RFS] = float(total)
    model._ensure_capacity(total)
