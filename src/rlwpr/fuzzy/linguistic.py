"""Rules a person can read: text, a table, and linguistic labels (docs/fuzzy.md).

A membership is stated either numerically — ``q1 is near 0.35 rad (±0.12)``,
centre and σ — or, given a *partition* of an input into a few labelled fuzzy
sets (e.g. LOW / MID / HIGH), by the best-matching label and its similarity,
``q1 is MID (0.83)``. Similarity is the fuzzy Jaccard index
``S(A, B) = ∫min(A, B) / ∫max(A, B)`` (1: the same set, 0: disjoint), the usual
measure of rule-base simplification (Setnes et al., IEEE TSMC-B 28(3), 1998),
computed numerically.

A summary of a big rule base (``rule_texts(..., only_constrained=True,
max_terms=4)``, the default of ``rlwpr rules``) leaves out the memberships
that do not constrain a rule — those whose degree stays at or above 0.5 over
the input's whole range (:func:`constrained`), typically inputs along which
the RF has grown wide, σ ≫ the range — and lists only the consequent terms
that matter most over the range (``|a_i|·(hi − lo)/2``), naming how many
smaller ones were left out.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # rules imports this module (extract_rules); annotations only here
    from .rules import RuleBase

#: Partition: per input, label → (centre, sigma) of a Gaussian fuzzy set.
Partition = list[dict[str, tuple[float, float]]]

_FWHM = 2.0 * math.sqrt(2.0 * math.log(2.0))  # full width at half maximum / σ


def even_partition(labels: Sequence[str], lo: float, hi: float) -> dict[str, tuple[float, float]]:
    """Labels evenly spread over [lo, hi]: Gaussian sets whose neighbours cross at 0.5.

    One label: centred, σ = (hi − lo)/FWHM. Raises ValueError on no/duplicate
    labels or an empty interval.
    """
    labs = [str(s).strip() for s in labels]
    if not labs or any(not s for s in labs):
        raise ValueError("labels must be a non-empty list of non-empty names")
    if len(set(labs)) != len(labs):
        raise ValueError(f"labels must be distinct, got {labs}")
    if not (math.isfinite(lo) and math.isfinite(hi)) or not hi > lo:
        raise ValueError(f"the range must satisfy lo < hi (finite), got [{lo}, {hi}]")
    if len(labs) == 1:
        return {labs[0]: (0.5 * (lo + hi), (hi - lo) / _FWHM)}
    h = (hi - lo) / (len(labs) - 1)
    return {s: (lo + i * h, h / _FWHM) for i, s in enumerate(labs)}


def similarity(c1: float, s1: float, c2: float, s2: float, points: int = 801) -> float:
    """Jaccard similarity ∫min/∫max of two Gaussian memberships (centre, σ)."""
    lo = min(c1 - 5 * s1, c2 - 5 * s2)
    hi = max(c1 + 5 * s1, c2 + 5 * s2)
    x = np.linspace(lo, hi, points)
    a = np.exp(-0.5 * ((x - c1) / s1) ** 2)
    b = np.exp(-0.5 * ((x - c2) / s2) ** 2)
    return float(np.minimum(a, b).sum() / np.maximum(a, b).sum())


def default_ranges(rb: RuleBase) -> list[tuple[float, float]]:
    """Per input, the span of the rule centres (RFs are created where the data
    are, so this is the data range); ±2σ around a single centre."""
    n = rb.n_in
    if rb.n_rules == 0:
        return [(0.0, 1.0)] * n
    lo = rb.centre.min(axis=0)
    hi = rb.centre.max(axis=0)
    pad = np.where(hi > lo, 0.0, 2.0 * rb.sigma.max(axis=0))
    return [(float(a - d), float(b + d)) for a, b, d in zip(lo, hi, pad, strict=True)]


def constrained(rb: RuleBase, ranges: Sequence[tuple[float, float]] | None = None,
                level: float = 0.5) -> np.ndarray:
    """(K, n) bool: does rule k's membership on input i fall below ``level`` somewhere in
    the input's range (``ranges``, default ``rb.extra["input_range"]``)? False means the
    rule accepts the whole range on that input ("any"), so a summary can leave it out."""
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level!r}")
    if ranges is None:
        ranges = rb.extra.get("input_range") or default_ranges(rb)
    rr = np.asarray(ranges, dtype=float).reshape(rb.n_in, 2)
    # farthest point of the range from the centre, in σ; degree there is exp(-d²/2)
    far = np.maximum(np.abs(rb.centre - rr[:, 0]), np.abs(rb.centre - rr[:, 1]))
    return far / rb.sigma > math.sqrt(-2.0 * math.log(level))


def make_partition(rb: RuleBase, labels: Any,
                   ranges: Sequence[tuple[float, float]] | None = None) -> Partition:
    """A per-input partition from ``labels``.

    * a sequence of names (or a comma-separated string) such as
      ``["LOW", "MID", "HIGH"]``: the same names on every input, evenly spread
      over the input's range (``ranges[i]``; default: ``rb.extra["input_range"]``,
      set by :func:`extract_rules` for the whole rule base so that it survives
      :meth:`RuleBase.top`, else :func:`default_ranges`);
    * a mapping label → (centre, sigma): the same user-given sets on every input;
    * a sequence of n such mappings, or a mapping input name → mapping: one per input.
    """
    n = rb.n_in
    if ranges is None:
        ranges = rb.extra.get("input_range") or default_ranges(rb)
    rr = [tuple(float(v) for v in r) for r in ranges]
    if len(rr) != n or any(len(r) != 2 for r in rr):
        raise ValueError(f"ranges must be {n} pairs (lo, hi)")
    if isinstance(labels, str):
        labels = [s.strip() for s in labels.split(",")]
    if isinstance(labels, Mapping):
        keys = list(labels)
        if keys and set(keys) <= set(rb.input_names or ()) and all(
                isinstance(v, Mapping) for v in labels.values()):
            missing = [s for s in (rb.input_names or ()) if s not in labels]
            if missing:
                raise ValueError(f"no labels given for input(s) {missing}")
            return [_check_sets(labels[s], s) for s in (rb.input_names or ())]
        sets = _check_sets(labels, "every input")
        return [dict(sets) for _ in range(n)]
    if isinstance(labels, Sequence) and labels and all(isinstance(v, Mapping) for v in labels):
        if len(labels) != n:
            raise ValueError(f"expected {n} label sets (one per input), got {len(labels)}")
        return [_check_sets(v, (rb.input_names or ())[i]) for i, v in enumerate(labels)]
    if isinstance(labels, Sequence) and all(isinstance(v, str) for v in labels):
        return [even_partition(labels, lo, hi) for lo, hi in rr]
    raise TypeError("labels must be a list of names, a mapping label -> (centre, sigma), or "
                    "one such mapping per input")


def _check_sets(sets: Any, where: str) -> dict[str, tuple[float, float]]:
    if not isinstance(sets, Mapping) or not sets:
        raise ValueError(f"labels for {where} must be a non-empty mapping label -> "
                         "(centre, sigma)")
    out: dict[str, tuple[float, float]] = {}
    for k, v in sets.items():
        try:
            c, s = (float(t) for t in v)
        except (TypeError, ValueError):
            raise ValueError(f"label {k!r} of {where} must be (centre, sigma), got {v!r}") \
                from None
        if not (math.isfinite(c) and math.isfinite(s) and s > 0):
            raise ValueError(f"label {k!r} of {where}: need a finite centre and sigma > 0, "
                             f"got ({c}, {s})")
        out[str(k)] = (c, s)
    return out


def best_label(c: float, s: float, sets: Mapping[str, tuple[float, float]]) -> tuple[str, float]:
    """The label of ``sets`` most similar to the membership (c, s), and its similarity."""
    best, sim = "", -1.0
    for lab, (c2, s2) in sets.items():
        v = similarity(c, s, c2, s2)
        if v > sim:
            best, sim = lab, v
    return best, sim


def _fmt(v: float, p: int) -> str:
    return f"{v:.{p}g}"


def _unit(u: str) -> str:
    return f" {u}" if u else ""


def _consequent(rb: RuleBase, k: int, p: int, max_terms: int | None = None,
                weights: np.ndarray | None = None) -> str:
    names = rb.input_names or ()
    a0 = rb.intercept_raw[k] if rb.is_recurrent else rb.intercept[k]
    terms = []
    for i, name in enumerate(names):
        v = rb.slope[k, i]
        terms.append((abs(v) * (1.0 if weights is None else weights[i]),
                      f"{'-' if v < 0 else '+'} {_fmt(abs(v), p)}·{name}"))
    if max_terms is not None and len(terms) > max_terms:
        keep = sorted(range(len(terms)), key=lambda t: -terms[t][0])[:max_terms]
        dropped = len(terms) - max_terms
        terms = [terms[t] for t in sorted(keep)]
        terms.append((0.0, f"+ … ({dropped} smaller input term{'s' if dropped > 1 else ''})"))
    out = [_fmt(a0, p)] + [t for _, t in terms]
    if rb.is_recurrent:
        assert rb.beta_rec is not None
        who = "ρ" if rb.recurrence == "local" else rb.output_name
        for i in range(rb.order):
            v = rb.beta_rec[k, i]
            out.append(f"{'-' if v < 0 else '+'} {_fmt(abs(v), p)}·{who}[t-{i + 1}]")
    return " ".join(out)


def rule_texts(rb: RuleBase, labels: Any = None,
               ranges: Sequence[tuple[float, float]] | None = None,
               precision: int = 3, stats: bool = True, only_constrained: bool = False,
               max_terms: int | None = None) -> list[str]:
    """One sentence per rule, e.g.
    ``IF q1 is near 0.35 rad (±0.12) AND q2 is MID (0.83) THEN tau2 = 0.1 + 2.3·q1 …``.

    labels: None (numeric memberships) or a partition spec of
    :func:`make_partition`, then each membership is named by its best label
    and the similarity; with labels given as names (an even partition), a
    membership that does not constrain the rule (:func:`constrained`) reads
    "is any". Names and units come from the rule base
    (``input_names``, ``input_units``, ``output_name``, ``output_unit``).
    For local recurrence, ``ρ[t-i]`` is the rule's own output i steps back
    (the network's where the rule did not fire then); for global recurrence
    the network's output.

    only_constrained: leave out the memberships that do not constrain the rule
    (:func:`constrained`; a rule constrained on no input reads "IF anywhere").
    max_terms: at most this many input terms in the consequent, the largest
    over the range (``|a_i|·(hi − lo)/2``); the count of the others is named.
    """
    if isinstance(precision, bool) or not isinstance(precision, numbers.Integral) \
            or not 1 <= precision <= 17:
        raise ValueError(f"precision must be an integer in [1, 17], got {precision!r}")
    if max_terms is not None and (isinstance(max_terms, bool) or not isinstance(
            max_terms, numbers.Integral) or max_terms < 0):
        raise ValueError(f"max_terms must be None or a non-negative integer, got {max_terms!r}")
    part = None if labels is None else make_partition(rb, labels, ranges)
    names = rb.input_names or ()
    units = rb.input_units or ("",) * rb.n_in
    rr = np.asarray(ranges if ranges is not None else
                    rb.extra.get("input_range") or default_ranges(rb), dtype=float)
    cons = constrained(rb, rr)
    named = isinstance(labels, str) or (isinstance(labels, Sequence) and bool(labels)
                                        and all(isinstance(v, str) for v in labels))
    half = 0.5 * (rr[:, 1] - rr[:, 0])
    out = []
    for k in range(rb.n_rules):
        parts = []
        for i, name in enumerate(names):
            if only_constrained and not cons[k, i]:
                continue
            c, s = rb.centre[k, i], rb.sigma[k, i]
            num = f"{_fmt(c, precision)}{_unit(units[i])} (±{_fmt(s, precision)})"
            if part is None:
                parts.append(f"{name} is near {num}")
            elif named and not cons[k, i]:  # no even label fits a set wider than the range
                parts.append(f"{name} is any (±{_fmt(s, precision)})")
            else:
                lab, sim = best_label(c, s, part[i])
                parts.append(f"{name} is {lab} ({sim:.2f})")
        cond = " AND ".join(parts) if parts else "anywhere (no input constrained)"
        text = (f"IF {cond} THEN {rb.output_name} = "
                f"{_consequent(rb, k, precision, max_terms, half)}{_unit(rb.output_unit)}")
        if stats:
            text += f"   [n={rb.n_data[k]:.0f}, mse={_fmt(rb.mse[k], precision)}]"
        out.append(text)
    return out


def rule_table(rb: RuleBase, labels: Any = None,
               ranges: Sequence[tuple[float, float]] | None = None) -> list[dict[str, Any]]:
    """One dict per rule: ``rule`` (1-based), ``rf`` (RF index), per input
    ``<name>.centre``, ``<name>.sigma`` (and ``<name>.label``, ``<name>.sim``
    with labels), ``intercept`` (uncentred, see RuleBase.intercept_raw),
    ``<name>.slope``, ``beta_rec[i]`` (recurrent), ``n_data``, ``mse``."""
    part = None if labels is None else make_partition(rb, labels, ranges)
    names = rb.input_names or ()
    rows = []
    for k in range(rb.n_rules):
        row: dict[str, Any] = {"rule": k + 1, "rf": int(rb.index[k]) if rb.index is not None
                               else -1}
        for i, name in enumerate(names):
            row[f"{name}.centre"] = float(rb.centre[k, i])
            row[f"{name}.sigma"] = float(rb.sigma[k, i])
            if part is not None:
                lab, sim = best_label(rb.centre[k, i], rb.sigma[k, i], part[i])
                row[f"{name}.label"] = lab
                row[f"{name}.sim"] = sim
        row["intercept"] = float(rb.intercept_raw[k])
        for i, name in enumerate(names):
            row[f"{name}.slope"] = float(rb.slope[k, i])
        for i in range(rb.order):
            assert rb.beta_rec is not None
            row[f"beta_rec[{i + 1}]"] = float(rb.beta_rec[k, i])
        row["n_data"] = float(rb.n_data[k])
        row["mse"] = float(rb.mse[k])
        rows.append(row)
    return rows


def format_table(rows: Sequence[Mapping[str, Any]], precision: int = 4) -> str:
    """A fixed-width text table of :func:`rule_table` rows (columns of the first row)."""
    if not rows:
        return "(no rules)"
    cols = list(rows[0])

    def cell(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.{precision}g}"
        return str(v)

    cells = [[cell(r.get(c, "")) for c in cols] for r in rows]
    widths = [max(len(c), *(len(r[i]) for r in cells)) for i, c in enumerate(cols)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(cols, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(v.rjust(w) for v, w in zip(r, widths, strict=True)) for r in cells]
    return "\n".join(lines)
