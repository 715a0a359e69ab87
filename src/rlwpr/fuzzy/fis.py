"""Export to MATLAB ``.fis`` (and fuzzylite ``.fll``), and import of ``.fis``.

``to_fis`` writes one Sugeno system per network output, in the text format of
the MATLAB Fuzzy Logic Toolbox (``readfis``), also read by Octave's
fuzzy-logic-toolkit and by fuzzylite's C++ FisImporter:

* ``[System]``: ``Type='sugeno'``, ``AndMethod='prod'``, ``ImpMethod='prod'``,
  ``AggMethod='sum'``, ``DefuzzMethod='wtaver'`` — product T-norm and
  weighted average, the network's eqs. (6), (8);
* one ``gaussmf [sigma c]`` per rule and input (MF k of every input belongs to
  rule k); the input range is the span of the rules ± 3σ (or ``input_ranges``);
* one ``linear`` output MF per rule: the coefficients of the inputs in input
  order, then the constant;
* ``[Rules]``: ``k k … k, k (1) : 1`` — rule k, weight 1, AND.

Numbers are written with 17 significant digits, so the exported system is the
rule base to the last bit.

Limits (each refused with a ValueError that says so):

* a ``.fis`` system has no firing-strength cut-off: every rule takes part. It
  equals the network predicting with ``cutoff=0``
  (``model.predict(X, cutoff=0)``) and differs from the default 0.001 by at
  most the contribution of rules firing below 0.001;
* the bisquare kernel ``(1 − q/4)²`` is not a product of per-input memberships,
  so it has no ``.fis`` equivalent;
* recurrent rule bases (RLWPR): with ``recurrent="inputs"`` the m previous
  outputs become m extra inputs ``<output>_prev1 … _prevm`` that no rule
  premise uses (index 0, "don't care"; each has one wide ``trapmf`` that never
  matters), with the rule's β_rec as their linear coefficients and the
  uncentred intercept (``RuleBase.intercept_raw``) as the constant. The
  caller feeds the network's previous outputs. That is exact for
  ``recurrence="global"`` (the default choice there); for local recurrence
  every rule feeds back its *own* output, which a shared input cannot carry,
  so ``recurrent="inputs"`` is then an approximation that must be asked for.
  ``recurrent="drop"`` exports the consequents without the recurrent term
  (ρ at its centre beta0: y_k = a_k0 + a_kᵀx).

``from_fis`` reads such a file back into a :class:`RuleBase` (Sugeno, prod,
wtaver, gaussmf premises on every regular input, linear or constant outputs,
rule weight 1); inputs no rule premise uses become recurrent inputs, read as
``recurrence="global"``.

``to_fll`` writes the same system in fuzzylite's own FLL language
(``fl.FllImporter().from_string(text)``), for the Python fuzzylite library.
"""

from __future__ import annotations

import os
import re
from typing import Any

import numpy as np

from .._files import write_text
from ..network import Network
from .rules import SIGMA_MIN, Array, RuleBase, extract_rules

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")


def _num(v: float) -> str:
    return f"{float(v):.17g}"


def _rule_base(obj: Any, output: int, **kw: Any) -> RuleBase:
    if isinstance(obj, RuleBase):
        if kw:
            raise TypeError(f"unexpected keyword(s) with a RuleBase: {', '.join(sorted(kw))}")
        return obj
    if isinstance(obj, Network):
        return extract_rules(obj, output=output, **kw)
    raise TypeError(f"expected a network or a RuleBase, got {type(obj).__name__}")


def _export_plan(rb: RuleBase, recurrent: str | None) -> tuple[list[str], Array, Array, int]:
    """Input names, the coefficient matrix (K, n_inputs) and constants (K,) to export,
    and the number of recurrent inputs."""
    if rb.kernel != "gaussian":
        raise ValueError("the bisquare kernel is not a product of per-input memberships: it "
                         "has no exact .fis/.fll equivalent (train with kernel='gaussian')")
    if rb.n_rules == 0:
        raise ValueError("the rule base has no rules (no trustworthy receptive field yet)")
    names = list(rb.input_names or ())
    for s in [*names, rb.output_name]:
        if not _NAME_RE.match(s):
            raise ValueError(f"variable name {s!r} is not a valid identifier for .fis/.fll "
                             "(letters, digits, '_' and '.', not starting with a digit)")
    if not rb.is_recurrent:
        if rb.background_slope is not None:
            # the background rule folded into every consequent: Σw(y_k + b)/Σw = ŷ_RF + b,
            # exact wherever a rule fires (a .fis has no additive term for "no rule fires")
            return (names, rb.slope + rb.background_slope,
                    rb.intercept + rb.background_intercept, 0)
        return names, rb.slope, rb.intercept, 0
    if recurrent is None:
        if rb.recurrence != "global":
            raise ValueError(
                "local recurrence feeds each rule its own past outputs, which no fuzzy-system "
                "input can carry: pass recurrent='inputs' (approximation: the network's past "
                "outputs as extra inputs) or recurrent='drop' (static part only)")
        recurrent = "inputs"
    if recurrent == "drop":
        return names, rb.slope, rb.intercept, 0
    if recurrent != "inputs":
        raise ValueError(f"recurrent must be None, 'inputs' or 'drop', got {recurrent!r}")
    assert rb.beta_rec is not None
    rec = [f"{rb.output_name}_prev{i + 1}" for i in range(rb.order)]
    clash = set(rec) & set(names)
    if clash:
        raise ValueError(f"input names clash with the recurrent inputs: {sorted(clash)}")
    coef = np.concatenate([rb.slope, rb.beta_rec], axis=1)
    return names + rec, coef, rb.intercept_raw, rb.order


def _ranges(rb: RuleBase, input_ranges: Any, output_range: Any, n_rec: int,
            coef: Array, const: Array) -> tuple[list[tuple[float, float]], tuple[float, float]]:
    n = rb.n_in
    if input_ranges is None:
        lo = (rb.centre - 3 * rb.sigma).min(axis=0)
        hi = (rb.centre + 3 * rb.sigma).max(axis=0)
        rr = [(float(a), float(b)) for a, b in zip(lo, hi, strict=True)]
    else:
        rr = [tuple(float(v) for v in r) for r in input_ranges]
        if len(rr) != n or any(len(r) != 2 or not r[0] < r[1] for r in rr):
            raise ValueError(f"input_ranges must be {n} pairs (lo, hi) with lo < hi")
    # local outputs at the rule centres ± 3σ bound the output range (informative)
    y = const[:, None] + np.einsum("ki,kci->kc", coef[:, :n], np.stack(
        [rb.centre - 3 * rb.sigma, rb.centre, rb.centre + 3 * rb.sigma], axis=1))
    if output_range is None:
        ylo, yhi = float(y.min()), float(y.max())
        pad = max(yhi - ylo, abs(ylo), abs(yhi), 1.0)
        orng = (ylo - pad, yhi + pad)
    else:
        orng = tuple(float(v) for v in output_range)  # type: ignore[assignment]
        if len(orng) != 2 or not orng[0] < orng[1]:
            raise ValueError("output_range must be (lo, hi) with lo < hi")
    if n_rec:
        rr += [orng] * n_rec
    return rr, orng


def rule_base_to_fis(rb: RuleBase, *, name: str | None = None, recurrent: str | None = None,
                     input_ranges: Any = None, output_range: Any = None) -> str:
    """The ``.fis`` text of a rule base (see the module docstring)."""
    names, coef, const, n_rec = _export_plan(rb, recurrent)
    rr, orng = _ranges(rb, input_ranges, output_range, n_rec, coef, const)
    K, n = rb.n_rules, rb.n_in
    sysname = name or f"rlwpr_{rb.kind.lower()}_{rb.output_name}"
    lines = ["[System]", f"Name='{sysname}'", "Type='sugeno'", "Version=2.0",
             f"NumInputs={len(names)}", "NumOutputs=1", f"NumRules={K}", "AndMethod='prod'",
             "OrMethod='probor'", "ImpMethod='prod'", "AggMethod='sum'",
             "DefuzzMethod='wtaver'", ""]
    for i, nm in enumerate(names):
        lo, hi = rr[i]
        lines += [f"[Input{i + 1}]", f"Name='{nm}'", f"Range=[{_num(lo)} {_num(hi)}]"]
        if i < n:
            lines.append(f"NumMFs={K}")
            lines += [f"MF{k + 1}='r{k + 1}':'gaussmf',[{_num(rb.sigma[k, i])} "
                      f"{_num(rb.centre[k, i])}]" for k in range(K)]
        else:
            wide = hi - lo
            lines += ["NumMFs=1", f"MF1='any':'trapmf',[{_num(lo - wide)} {_num(lo)} "
                      f"{_num(hi)} {_num(hi + wide)}]"]
        lines.append("")
    lines += ["[Output1]", f"Name='{rb.output_name}'",
              f"Range=[{_num(orng[0])} {_num(orng[1])}]", f"NumMFs={K}"]
    for k in range(K):
        vals = " ".join(_num(v) for v in [*coef[k], const[k]])
        lines.append(f"MF{k + 1}='r{k + 1}':'linear',[{vals}]")
    lines += ["", "[Rules]"]
    for k in range(K):
        ante = " ".join([str(k + 1)] * n + ["0"] * n_rec)
        lines.append(f"{ante}, {k + 1} (1) : 1")
    return "\n".join(lines) + "\n"


def to_fis(model: Any, output: int = 0, path: str | os.PathLike[str] | None = None, *,
           name: str | None = None, recurrent: str | None = None,
           input_ranges: Any = None, output_range: Any = None, **rule_kw: Any) -> str:
    """MATLAB ``.fis`` text (Sugeno) of one output of a network (or of a RuleBase);
    also written to ``path`` if given. ``rule_kw`` go to :func:`extract_rules`
    (input_names, output_name, ...). See the module docstring for the limits."""
    rb = _rule_base(model, output, **rule_kw)
    text = rule_base_to_fis(rb, name=name, recurrent=recurrent, input_ranges=input_ranges,
                            output_range=output_range)
    if path is not None:
        write_text(path, text)
    return text


def to_fll(model: Any, output: int = 0, path: str | os.PathLike[str] | None = None, *,
           name: str | None = None, recurrent: str | None = None,
           input_ranges: Any = None, output_range: Any = None, **rule_kw: Any) -> str:
    """The same Sugeno system in fuzzylite's FLL language (``fl.FllImporter``).

    Conjunction AlgebraicProduct, defuzzifier WeightedAverage TakagiSugeno,
    ``lock-range: false`` everywhere (values outside the ranges are not
    clipped), default output ``nan`` where no rule fires (the network says 0).
    """
    rb = _rule_base(model, output, **rule_kw)
    names, coef, const, n_rec = _export_plan(rb, recurrent)
    rr, orng = _ranges(rb, input_ranges, output_range, n_rec, coef, const)
    K, n = rb.n_rules, rb.n_in
    lines = [f"Engine: {name or f'rlwpr_{rb.kind.lower()}_{rb.output_name}'}"]
    for i, nm in enumerate(names):
        lo, hi = rr[i]
        lines += [f"InputVariable: {nm}", "  enabled: true",
                  f"  range: {_num(lo)} {_num(hi)}", "  lock-range: false"]
        if i < n:
            lines += [f"  term: r{k + 1} Gaussian {_num(rb.centre[k, i])} "
                      f"{_num(rb.sigma[k, i])}" for k in range(K)]
        else:
            lines.append("  term: any Constant 1.0")
    lines += [f"OutputVariable: {rb.output_name}", "  enabled: true",
              f"  range: {_num(orng[0])} {_num(orng[1])}", "  lock-range: false",
              "  aggregation: none", "  defuzzifier: WeightedAverage TakagiSugeno",
              "  default: nan", "  lock-previous: false"]
    for k in range(K):
        vals = " ".join(_num(v) for v in [*coef[k], const[k]])
        lines.append(f"  term: r{k + 1} Linear {vals}")
    lines += ["RuleBlock: rules", "  enabled: true", "  conjunction: AlgebraicProduct",
              "  disjunction: none", "  implication: none", "  activation: General"]
    for k in range(K):
        ante = " and ".join(f"{names[i]} is r{k + 1}" for i in range(n))
        lines.append(f"  rule: if {ante} then {rb.output_name} is r{k + 1}")
    text = "\n".join(lines) + "\n"
    if path is not None:
        write_text(path, text)
    return text


# ============================================================================ import
def _parse_sections(text: str) -> dict[str, list[str]]:
    sections: dict[str, list[str]] = {}
    cur = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith(("%", "#")):
            continue
        m = re.fullmatch(r"\[(\w+)\]", line)
        if m:
            cur = m.group(1)
            if cur in sections:
                raise ValueError(f".fis: duplicate section [{cur}]")
            sections[cur] = []
            continue
        if cur is None:
            raise ValueError(f".fis: text before the first section: {line!r}")
        sections[cur].append(line)
    return sections


def _kv(lines: list[str], section: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for line in lines:
        if "=" not in line:
            raise ValueError(f".fis [{section}]: expected key=value, got {line!r}")
        k, v = line.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _unquote(s: str) -> str:
    s = s.strip()
    return s[1:-1] if len(s) >= 2 and s[0] == s[-1] == "'" else s


def _numbers(s: str, where: str) -> list[float]:
    s = s.strip()
    if not (s.startswith("[") and s.endswith("]")):
        raise ValueError(f".fis {where}: expected [numbers], got {s!r}")
    try:
        return [float(t) for t in s[1:-1].replace(",", " ").split()]
    except ValueError:
        raise ValueError(f".fis {where}: not a list of numbers: {s!r}") from None


_MF_RE = re.compile(r"^'([^']*)'\s*:\s*'([^']*)'\s*,\s*(\[.*\])$")


def _mfs(kv: dict[str, str], section: str) -> list[tuple[str, str, list[float]]]:
    try:
        count = int(kv.get("NumMFs", "0"))
    except ValueError:
        raise ValueError(f".fis [{section}]: NumMFs must be an integer") from None
    out = []
    for i in range(count):
        spec = kv.get(f"MF{i + 1}")
        if spec is None:
            raise ValueError(f".fis [{section}]: MF{i + 1} missing")
        m = _MF_RE.match(spec)
        if not m:
            raise ValueError(f".fis [{section}]: cannot read MF{i + 1}={spec!r}")
        out.append((m.group(1), m.group(2).lower(), _numbers(m.group(3),
                                                               f"[{section}] MF{i + 1}")))
    return out


def from_fis(text: str, output: int = 0, cutoff: float = 0.0) -> RuleBase:
    """Read ``.fis`` text (e.g. from :func:`to_fis`, MATLAB or Octave) into a RuleBase.

    Needs a Sugeno system with prod AND and wtaver defuzzification; every rule
    an AND of one ``gaussmf`` per regular input, weight 1; ``linear`` (or
    ``constant``) output MFs. Inputs that no rule premise uses are recurrent
    inputs (their coefficients are β_rec, ``recurrence="global"``). The rule
    statistics (n_data, mse) are unknown there and read as 0. ``cutoff`` is the
    firing-strength threshold stored with the rules: 0 (a ``.fis`` system has
    none); pass 0.001 to evaluate as the network does. Anything else raises
    ValueError naming the problem.
    """
    if not isinstance(text, str):
        raise TypeError(f"from_fis expects the .fis text as a str, got {type(text).__name__}")
    sec = _parse_sections(text)
    if "System" not in sec or "Rules" not in sec:
        raise ValueError(".fis: [System] and [Rules] sections are required")
    system = _kv(sec["System"], "System")
    typ = _unquote(system.get("Type", "")).lower()
    if typ != "sugeno":
        raise ValueError(f".fis: only Sugeno (TSK) systems can become rules, got Type={typ!r}")
    for key, want in (("AndMethod", "prod"), ("DefuzzMethod", "wtaver")):
        got = _unquote(system.get(key, want)).lower()
        if got != want:
            raise ValueError(f".fis: {key} must be '{want}' for an rlwpr rule base, got {got!r}")
    try:
        n_inputs = int(system.get("NumInputs", "0"))
        n_outputs = int(system.get("NumOutputs", "0"))
    except ValueError:
        raise ValueError(".fis: NumInputs/NumOutputs must be integers") from None
    if not 0 <= output < n_outputs:
        raise ValueError(f"output must be in [0, {n_outputs}), got {output!r}")
    inputs = []
    for i in range(n_inputs):
        s = f"Input{i + 1}"
        if s not in sec:
            raise ValueError(f".fis: section [{s}] missing")
        kv = _kv(sec[s], s)
        inputs.append((_unquote(kv.get("Name", f"x{i + 1}")), _mfs(kv, s)))
    so = f"Output{output + 1}"
    if so not in sec:
        raise ValueError(f".fis: section [{so}] missing")
    okv = _kv(sec[so], so)
    out_name = _unquote(okv.get("Name", "y"))
    out_mfs = _mfs(okv, so)
    # rules: "i1 i2 ... in, o1 ... (w) : c"
    rules = []
    for line in sec["Rules"]:
        m = re.fullmatch(r"([-\d\s]+),([-\d\s]+)\(([^)]*)\)\s*:\s*(\d+)", line)
        if not m:
            raise ValueError(f".fis [Rules]: cannot read {line!r}")
        ante = [int(t) for t in m.group(1).split()]
        cons = [int(t) for t in m.group(2).split()]
        if len(ante) != n_inputs or len(cons) != n_outputs:
            raise ValueError(f".fis [Rules]: wrong number of entries in {line!r}")
        if float(m.group(3)) != 1.0:
            raise ValueError(f".fis [Rules]: rule weights other than 1 are not supported "
                             f"({line!r})")
        if m.group(4) != "1":
            raise ValueError(f".fis [Rules]: only AND rules (connection 1) are supported "
                             f"({line!r})")
        if any(a < 0 for a in ante) or cons[output] <= 0:
            raise ValueError(f".fis [Rules]: negated or missing terms are not supported "
                             f"({line!r})")
        rules.append((ante, cons[output]))
    if not rules:
        raise ValueError(".fis: no rules")
    used = [any(r[0][i] != 0 for r in rules) for i in range(n_inputs)]
    regular = [i for i in range(n_inputs) if used[i]]
    rec = [i for i in range(n_inputs) if not used[i]]
    if not regular:
        raise ValueError(".fis: no input is used by a rule premise")
    K, n = len(rules), len(regular)
    centre = np.zeros((K, n))
    sigma = np.zeros((K, n))
    slope = np.zeros((K, n))
    icpt = np.zeros(K)
    brec = np.zeros((K, len(rec)))
    for k, (ante, oi) in enumerate(rules):
        for col, i in enumerate(regular):
            a = ante[i]
            name, mfs = inputs[i]
            if a == 0:
                raise ValueError(f".fis: rule {k + 1} does not use input {name!r} (don't care); "
                                 "rlwpr rules need a Gaussian membership on every input")
            if a > len(mfs):
                raise ValueError(f".fis: rule {k + 1} names MF {a} of input {name!r}, which "
                                 f"has {len(mfs)}")
            _, typ, p = mfs[a - 1]
            if typ != "gaussmf" or len(p) != 2:
                raise ValueError(f".fis: input {name!r} MF {a} is {typ!r}; only gaussmf "
                                 "[sigma c] premises are supported")
            sigma[k, col], centre[k, col] = p
        if oi > len(out_mfs):
            raise ValueError(f".fis: rule {k + 1} names output MF {oi}, which does not exist")
        _, typ, p = out_mfs[oi - 1]
        if typ == "constant" and len(p) == 1:
            icpt[k] = p[0]
        elif typ == "linear" and len(p) == n_inputs + 1:
            slope[k] = [p[i] for i in regular]
            brec[k] = [p[i] for i in rec]
            icpt[k] = p[-1]
        else:
            raise ValueError(f".fis: output MF {oi} is {typ!r} with {len(p)} parameters; need "
                             f"'linear' with {n_inputs + 1} or 'constant' with 1")
    if np.any(sigma <= 0):
        raise ValueError(".fis: gaussmf sigma must be > 0")
    if np.any(sigma < SIGMA_MIN):
        raise ValueError(f".fis: gaussmf sigma must be >= {SIGMA_MIN:g} (1/sigma² of a "
                         "narrower membership overflows)")
    return RuleBase(
        centre=centre, sigma=sigma, slope=slope, intercept=icpt,
        beta_rec=brec if rec else None, beta0=np.zeros(K),
        kind="RLWPR" if rec else "LWPR",
        recurrence="global" if rec else None,
        cutoff=cutoff,
        input_names=tuple(inputs[i][0] for i in regular), output_name=out_name,
        extra={"fis_name": _unquote(system.get("Name", ""))},
    )
