"""The parameter table of the networks: per parameter its type, range, default and meaning.

One declaration per parameter (the style of scikit-learn's ``_parameter_constraints``):
a :class:`Param` holds the default, a constraint (:class:`Real`, :class:`Integer`,
:class:`Boolean`, :class:`Options`, or an array kind checked against the network's
size) and one line of meaning. The tables:

* :data:`BASE` — every network (LWPR, RFWR, RLWPR): ``lwpr.md`` §3;
* :data:`LINEAR` — the global linear part of LWPR and RFWR (:mod:`rlwpr.linear_part`);
* :data:`RFWR_ONLY` — RFWR's local RLS;
* :data:`RECURRENT` — RLWPR's own (:mod:`rlwpr.recurrent`), and the base parameters
  whose default differs for RLWPR.

Each network class holds its table as ``_PARAMETERS`` (``Network``: BASE; LWPR: BASE +
LINEAR; RFWR: + RFWR_ONLY; RLWPR: BASE + RECURRENT) and validates every parameter
through it (:func:`check`): unknown names are a ``TypeError`` listing the known ones;
a wrong value is a ``ValueError`` (``TypeError`` for a non-boolean flag) naming the
parameter, what it must be, and what it got. The scikit-learn wrappers take their
defaults from these tables (``tests/test_params.py`` checks), the CLI and the
configuration files check names and values through the networks, and
``docs/parameters.md`` is generated from the tables::

    python -c "import rlwpr._params as p; p.write_markdown('docs/parameters.md')"

(``tests/test_params.py`` fails when the page and the tables differ).

Adding a parameter: one :class:`Param` in the right table, its packing into ``prm``
where the kernels read it (``Network._build_prm`` or a subclass's ``_extra_prm``),
then regenerate the page.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._kernels.weights import KERNEL_IDS

__all__ = ["BASE", "LINEAR", "RECURRENT", "RFWR_ONLY", "Boolean", "Indices", "Integer", "Matrix",
           "Options", "Param", "Real", "Scales", "check", "check_names", "defaults", "markdown",
           "write_markdown"]


def _fmt(x: float) -> str:
    """A bound as the messages and the page print it (0.0, 1.0, 4096, 1e+12)."""
    if isinstance(x, numbers.Integral):
        return str(x)
    return repr(float(x)) if x == 0 or 1e-4 <= abs(x) < 1e6 else f"{x:g}"


@dataclass(frozen=True)
class Real:
    """A finite real number in [lo, hi] (an open end with ``lo_open`` / ``hi_open``);
    ``none``: None is allowed too (its meaning in the parameter's doc)."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    none: bool = False
    kind = "float"

    def check(self, name: str, v: Any) -> float | None:
        if v is None and self.none:
            return None
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            raise ValueError(f"{name} must be {'None or ' if self.none else ''}a finite number, "
                             f"got {v!r}")
        f = float(v)
        if self.lo is not None and (f < self.lo or (self.lo_open and f == self.lo)):
            raise ValueError(f"{name} must be {'>' if self.lo_open else '>='} "
                             f"{_fmt(self.lo)}, got {f}")
        if self.hi is not None and (f > self.hi or (self.hi_open and f == self.hi)):
            raise ValueError(f"{name} must be {'<' if self.hi_open else '<='} "
                             f"{_fmt(self.hi)}, got {f}")
        return f

    def range_text(self) -> str:
        lo = "−∞" if self.lo is None else _fmt(self.lo)
        hi = "∞" if self.hi is None else _fmt(self.hi)
        left = "(" if self.lo_open or self.lo is None else "["
        right = ")" if self.hi_open or self.hi is None else "]"
        return f"{left}{lo}, {hi}{right}" + (" or None" if self.none else "")


@dataclass(frozen=True)
class Integer:
    """An integer (not a bool) in [lo, hi] (hi None: no upper bound); ``none``: or None."""

    lo: int = 1
    hi: int | None = None
    none: bool = False
    kind = "int"

    def check(self, name: str, v: Any) -> int | None:
        if v is None and self.none:
            return None
        if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < self.lo or (
                self.hi is not None and v > self.hi):
            what = (f"an integer in [{self.lo}, {self.hi}]" if self.hi is not None else
                    "a positive integer" if self.lo == 1 else f"an integer >= {self.lo}")
            raise ValueError(f"{name} must be {'None or ' if self.none else ''}{what}, "
                             f"got {v!r}")
        return int(v)

    def range_text(self) -> str:
        hi = "∞)" if self.hi is None else f"{self.hi}]"
        return f"[{self.lo}, {hi}" + (" or None" if self.none else "")


@dataclass(frozen=True)
class Boolean:
    """True or False (numpy's bool too); anything else is a TypeError."""

    kind = "bool"

    def check(self, name: str, v: Any) -> bool:
        if not isinstance(v, bool | np.bool_):
            raise TypeError(f"{name} must be True or False, got {v!r}")
        return bool(v)

    def range_text(self) -> str:
        return "True, False"


@dataclass(frozen=True)
class Options:
    """One of a fixed set of strings."""

    choices: tuple[str, ...]
    kind = "str"

    def check(self, name: str, v: Any) -> str:
        if not isinstance(v, str) or v not in self.choices:
            raise ValueError(f"{name} must be one of {sorted(self.choices)}, got {v!r}")
        return v

    def range_text(self) -> str:
        return ", ".join(f'"{c}"' for c in self.choices)


@dataclass(frozen=True)
class Indices:
    """A sequence of distinct non-negative integers (input indices), stored as a tuple;
    checked against n_in by the network."""

    kind = "tuple of int"

    def check(self, name: str, v: Any) -> tuple[int, ...]:
        try:
            t = tuple(v)
        except TypeError:
            raise ValueError(f"{name} must be a sequence of input indices, got {v!r}") from None
        for i in t:
            if isinstance(i, bool) or not isinstance(i, numbers.Integral) or i < 0:
                raise ValueError(f"{name} must hold non-negative integers, got {v!r}")
        if len(set(t)) != len(t):
            raise ValueError(f"{name} must not repeat an index, got {v!r}")
        return tuple(int(i) for i in t)

    def range_text(self) -> str:
        return "distinct input indices"


@dataclass(frozen=True)
class Matrix:
    """init_D / init_alpha: a scalar, a vector of n_in or an n_in × n_in matrix; its
    shape and values are checked against n_in by ``Network._build_prm``
    (``positive_definite``: symmetric positive definite, else every element > 0)."""

    positive_definite: bool
    kind = "float or array"

    def check(self, name: str, v: Any) -> Any:
        return v  # needs n_in: network._square_param

    def range_text(self) -> str:
        return ("scalar·I, diagonal (n_in,) or (n_in, n_in); symmetric positive definite"
                if self.positive_definite else "scalar, (n_in,) or (n_in, n_in); every element > 0")


@dataclass(frozen=True)
class Scales:
    """norm_in / norm_out: None or positive finite scales, one per input / output (checked
    against the size by ``Network._norm``)."""

    of: str  # "n_in" or "n_out"
    kind = "None or array"

    def check(self, name: str, v: Any) -> Any:
        return v  # needs the size: network.Network._norm

    def range_text(self) -> str:
        return f"None, a scalar or ({self.of},); > 0"


Constraint = Real | Integer | Boolean | Options | Matrix | Scales


@dataclass(frozen=True)
class Param:
    """One parameter: its default, the constraint it must meet and what it does."""

    default: Any
    constraint: Constraint
    doc: str


def check(table: Mapping[str, Param], values: Mapping[str, Any]) -> dict[str, Any]:
    """Every value of ``values`` (a full parameter dict) checked against ``table``, in
    table order; returns the checked values (numbers as float / int). Raises
    ValueError / TypeError naming the first bad parameter."""
    return {name: par.constraint.check(name, values[name]) for name, par in table.items()}


def check_names(table: Mapping[str, Param], names: Any, owner: str) -> None:
    """TypeError listing unknown parameter names of ``owner`` (e.g. "LWPR") and the known."""
    unknown = sorted(set(names) - set(table))
    if unknown:
        raise TypeError(f"unknown parameter(s) for {owner}: {', '.join(unknown)}; "
                        f"known: {', '.join(sorted(table))}")


def defaults(table: Mapping[str, Param]) -> dict[str, Any]:
    """name → default of a table."""
    return {name: par.default for name, par in table.items()}


_GAUSS = "gaussian"

#: Every network's parameters, with the reference LWPR C library's defaults (lwpr.md §3).
BASE: dict[str, Param] = {
    "init_D": Param(25.0, Matrix(True),
                    "distance metric of a new RF on normalised inputs (activation "
                    "exp(−½(x−c)ᵀD(x−c)), width ≈ 1/√D); the parameter that matters most"),
    "init_alpha": Param(50.0, Matrix(False), "learning rate of the distance-metric gradient"),
    "penalty": Param(1e-6, Real(0.0), "weight of the penalty on large D in each RF's cost"),
    "w_gen": Param(0.1, Real(0.0, 1.0, lo_open=True),
                   "a new RF is created where no RF is activated above w_gen"),
    "w_prune": Param(1.0, Real(0.0, lo_open=True),
                     "two RFs both activated above w_prune: one is pruned (prune_rule)"),
    "add_threshold": Param(0.5, Real(0.0, lo_open=True),
                           "a PLS projection is added when it lowers the leave-one-out error "
                           "below this fraction of the previous one (PLS only)"),
    "diag_only": Param(True, Boolean(), "diagonal distance metric (False: full, rotated RFs)"),
    "update_D": Param(True, Boolean(), "learn the distance metric (False: RFs keep init_D)"),
    "meta": Param(False, Boolean(), "meta-learning of the distance-metric learning rates"),
    "meta_rate": Param(250.0, Real(0.0), "learning rate of the meta-learning"),
    # at least 0.5 (a memory of two samples): 1e-100 put NaN into the statistics
    # (divisions by λ), 1e-3 … 0.5 stayed finite on 5,000 samples of a constant input
    "init_lambda": Param(0.999, Real(0.5, 1.0, hi_open=True),
                         "forgetting factor of a new RF"),
    "final_lambda": Param(0.99999, Real(0.5, 1.0, hi_open=True),
                          "forgetting factor the RFs anneal towards"),
    "tau_lambda": Param(0.9999, Real(0.0, 1.0, hi_open=True),
                        "annealing rate from init_lambda to final_lambda"),
    "init_S2": Param(1e-10, Real(0.0, lo_open=True),
                     "initial sum of squared projections (PLS statistics)"),
    "kernel": Param(_GAUSS, Options(tuple(KERNEL_IDS)),  # the kernel registry's names
                    "activation profile of an RF (bisquare: compact support)"),
    "w_cutoff": Param(0.001, Real(0.0, 1.0, hi_open=True),
                      "activation below which an RF takes no part in an update"),
    "prune_rule": Param("wider", Options(("narrower", "wider")),
                        "which of two overlapping RFs is pruned: wider = the C library's "
                        "rule, narrower = the papers' reading"),
    "max_rfs": Param(None, Integer(1, none=True), "cap on RFs per output (None: no cap)"),
    "add_projections": Param(True, Boolean(), "let PLS add projections (PLS only)"),
    "template_projections": Param(True, Boolean(),
                                  "an RF created next to a trustworthy one takes its number "
                                  "of projections (False: 2)"),
    "norm_in": Param(None, Scales("n_in"),
                     "inputs are divided by it (None: 1, or the data's standard deviations "
                     "on the first fit)"),
    "norm_out": Param(None, Scales("n_out"),
                      "outputs are divided by it (None: 1, or the targets' standard "
                      "deviations on the first fit)"),
    "lookup": Param("full", Options(("full", "neighbours")),
                    "which RFs an update or prediction looks at: all, or the neighbours of "
                    "the previous winner (rlwpr.md §4)"),
    "max_neighbours": Param(32, Integer(1, 4096), "length of each RF's neighbour list"),
    "neighbour_margin": Param(0.0, Real(0.0, 1.0),
                              "the neighbour search also widens from RFs this fraction below "
                              "the cut-off (rlwpr.md §4)"),
    "robust": Param(None, Real(0.0, lo_open=True, none=True),
                    "None, or c: each target limited to ŷ ± c·confidence before it is "
                    "learned (docs/robustness.md)"),
}

#: The global linear part of LWPR / RFWR (rlwpr.linear_part).
LINEAR: dict[str, Param] = {
    "linear": Param(False, Boolean(),
                    "a global linear model learned by RLS, the RFs learning its residual; "
                    "helps where the test shares the training's region (E1: 0.025 vs 0.209 "
                    "quick; KUKA held-out trajectories 0.11 vs 0.25), hurts where the test "
                    "leaves it and the global fit extrapolates (KUKA last 30 % of each "
                    "trajectory 1.31 vs 0.95; benchmarks/lwpr_linear.py)"),
    "linear_lambda": Param(1.0, Real(0.0, 1.0, lo_open=True),
                           "forgetting factor of the linear part's RLS (1: none)"),
    "linear_P0": Param(1e4, Real(0.0, 1e12, lo_open=True, hi_open=True),
                       "initial inverse covariance of the linear part (ridge 1/linear_P0)"),
}

#: RFWR's local model (full RLS on [x − c; 1], lwpr.md §8).
RFWR_ONLY: dict[str, Param] = {
    "init_P": Param(1e4, Real(0.0, lo_open=True),
                    "initial inverse covariance P = init_P·I of each local RLS (ridge "
                    "1/init_P on normalised data)"),
}

#: RLWPR's parameters beyond BASE, and the BASE ones whose default differs (rlwpr.md).
RECURRENT: dict[str, Param] = {
    "order": Param(1, Integer(1), "recurrent history length m"),
    "recurrence": Param("local", Options(("local", "global")),
                        "local: each RF's own past outputs (the paper); global: the "
                        "network's"),
    "lambda_rec": Param(0.999, Real(0.0, 1.0, lo_open=True),
                        "forgetting factor of the recurrent RLS"),
    "alpha_reg": Param(0.1, Real(0.0),
                       "strength of the anti-wind-up regulariser relative to the recurrent "
                       "input's power (0: off)"),
    "p0": Param(100.0, Real(0.0, lo_open=True),
                "P_rec starts at p0·I (normalised data)"),
    "reg_schedule": Param("all", Options(("all", "cyclic")),
                          "the regulariser's virtual vectors: all every step, or one per step"),
    "teacher_forcing": Param(False, Boolean(),
                             "off-line training on the previous targets instead of the "
                             "network's own outputs"),
    "p_max": Param(1e12, Real(0.0, lo_open=True),
                   "bound on the largest diagonal element of P_rec (numerical guard)"),
    "gain_max": Param(0.99, Real(0.0, 1.0, lo_open=True, hi_open=True, none=True),
                      "keeps Σ|β_rec| ≤ gain_max < 1: each local recurrence stable "
                      "(None: off)"),
    "local_model": Param("pls", Options(("pls", "rls")),
                         "the local model: PLS as LWPR, or full RLS as RFWR (with init_P)"),
    "init_P": RFWR_ONLY["init_P"],
    "w_own_history": Param(0.1, Real(0.0, 1.0),
                           "an RF feeds back its own previous output only if its activation "
                           "was at least this (else the network's; rlwpr.md §1)"),
    "nonneg_recurrence": Param(False, Boolean(), "keep β_rec ≥ 0"),
    "input_history": Param((), Indices(),
                           "inputs whose difference x_i(n) − x_i(n−L) (L = history_lag) is "
                           "appended to the local models' inputs (input history; rlwpr.md "
                           "§1b)"),
    "history_lag": Param(1, Integer(1, 10_000),
                         "the input history's lag L in samples: the local models see "
                         "x_i(n) − x_i(n−L) (1: the one-step difference; rlwpr train sets "
                         "it from a log's sample rate; rlwpr.md §1b)"),
    "norm_warmup": Param(1000, Integer(0),
                         "streamed update() on a fresh network with norm_in / norm_out None: "
                         "the first this many samples are held back, the norms set to their "
                         "standard deviations, then all of them learned (0: norms 1)"),
    "outside": Param("clip", Options(("clip", "extrapolate")),
                     "prediction at an input outside the box of the network inputs learned "
                     "from (per input the smallest and largest value): clip: that at the "
                     "nearest point of the box; extrapolate: the local models' own "
                     "(rlwpr.md §1c)"),
    "gate_margin": Param(0.2, Real(0.0, 1.0, hi_open=True, none=True),
                         "an RF uses its recurrent term only while it lowers the RF's "
                         "error by this fraction (None: always)"),
    "guard_window": Param(0.3, Real(0.0, 1.0, hi_open=True),
                          "the network-level guard (end of fit, guard_recurrence) also "
                          "judges the last this fraction of every trajectory, from the "
                          "measured outputs before it: an output keeps its recurrence only "
                          "if it helps on both (0: whole trajectories only; rlwpr.md §2)"),
    # an RF created on-line next to a trained one starts with 2 projections: with the
    # template's (more) untrained projections on a trajectory's collinear samples its
    # slopes reached 100s within 25 updates and its first trustworthy prediction broke
    # the torque limits in E3 (FEL)
    "template_projections": Param(False, Boolean(),
                                  "as BASE; False for RLWPR: on trajectory data a new RF's "
                                  "extra untrained projections fitted slopes in the "
                                  "hundreds"),
}


def _tables() -> list[tuple[str, str, dict[str, Param]]]:
    return [("All networks (LWPR, RFWR, RLWPR)", "BASE", BASE),
            ("LWPR and RFWR: the global linear part", "LINEAR", LINEAR),
            ("RFWR (and RLWPR with local_model=\"rls\")", "RFWR_ONLY", RFWR_ONLY),
            ("RLWPR", "RECURRENT", RECURRENT)]


def _cell(v: Any) -> str:
    return f"`{v!r}`".replace("|", r"\|")


def markdown() -> str:
    """The text of ``docs/parameters.md``, generated from the tables."""
    lines = ["# Parameters", "",
             "<!-- generated from src/rlwpr/_params.py (write_markdown); do not edit: "
             "change the tables there -->", "",
             "Every parameter of `LWPR`, `RFWR` and `RLWPR` (`LWPR(n_in, n_out, **params)`): "
             "its type, the values it accepts, its default and what it does. The networks "
             "validate every parameter against this table when they are built: an unknown "
             "name is a `TypeError` listing the known ones, a value out of range a "
             "`ValueError` (a non-boolean flag a `TypeError`) naming the parameter and what "
             "it must be. The scikit-learn wrappers (`rlwpr.sklearn`) take the same "
             "defaults (their `init_D` defaults to `\"auto\"`), and `rlwpr train --param`, "
             "`rlwpr sweep` grids and `rlwpr reproduce --config` files are checked against "
             "it. The README's parameter guide says how to choose the values that matter.",
             ""]
    for title, ident, table in _tables():
        lines += [f"## {title}", "", f"Table `{ident}`.", "",
                  "| parameter | type | accepted values | default | what it does |",
                  "|---|---|---|---|---|"]
        for name, par in table.items():
            c = par.constraint
            rng, doc = c.range_text().replace("|", r"\|"), par.doc.replace("|", r"\|")
            lines.append(f"| `{name}` | {c.kind} | {rng} | {_cell(par.default)} | {doc} |")
        lines.append("")
    lines += ["Intervals: `[a, b]` includes both ends, `(a, b)` neither; `∞`: no bound. "
              "Numbers must be finite and not booleans; integers must be integers.", ""]
    return "\n".join(lines)


def write_markdown(path: str) -> None:
    """Write :func:`markdown` to ``path`` (``docs/parameters.md``)."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(markdown())
