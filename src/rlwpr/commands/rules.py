"""``rlwpr rules MODEL_FILE``: a saved network's fuzzy (TSK) rules, readable (docs/fuzzy.md).

Loads a model written by ``model.save(path)`` and extracts the rule base of one
output. By default it prints a *summary*: the 10 rules with the most data
support (``--top N`` for another number), each with only the inputs it
actually constrains (its membership falls below 0.5 somewhere in the input's
range; the others accept every value and are left out) and the 4 consequent
terms that matter most over the range. ``--all`` prints every rule in full
(every membership, every term); ``--table`` a table of the shown rules.

Inputs are named ``--names`` or, for the 6-output models of ``rlwpr train`` /
``rlwpr reproduce``, after the data set fields they were trained on (18
inputs: q_d, qd_d, qdd_d; 12: q_d, qd_d; joint j as q_d1 … q_d6), with units.
``--labels LOW,MID,HIGH`` names each membership by the best of labelled sets
spread evenly over the input's range, with their similarity (1: the same set).
``--fis PATH`` / ``--fll PATH`` also write the whole rule base as MATLAB
``.fis`` / fuzzylite ``.fll``; ``--plot PATH`` a PNG of the shown rules'
memberships (over the inputs' data ranges) and consequents.
"""

from __future__ import annotations

import argparse
import sys

from ._args import UsageError, input_file, int_range, output_file, plain_help

#: Input fields of the 6-output networks of ``rlwpr train`` by input count (as ``evaluate``).
_FIELDS = {18: ("q_d", "qd_d", "qdd_d"), 12: ("q_d", "qd_d"), 6: ("q_d",)}
_UNITS = {"q_d": "rad", "qd_d": "rad/s", "qdd_d": "rad/s^2", "q": "rad", "qd": "rad/s",
          "qdd": "rad/s^2"}
#: Rules of the default summary.
SUMMARY_RULES = 10
#: Consequent input terms of the default summary.
SUMMARY_TERMS = 4


def _split(s: str | None) -> list[str] | None:
    return None if s is None else [t.strip() for t in s.split(",")]


def default_names(model: object) -> tuple[list[str] | None, list[str] | None, str | None,
                                          str | None]:
    """(input names, input units, output name, output unit) of a model trained by
    ``rlwpr train`` / ``reproduce`` (6 outputs and 6, 12 or 18 inputs); Nones otherwise."""
    n_raw = int(getattr(model, "n_in_raw", model.n_in))  # type: ignore[attr-defined]
    n_out = model.n_out  # type: ignore[attr-defined]
    if n_out == 6:
        fields, target = _FIELDS.get(n_raw), "tau_ff"
    else:  # an imported robot log's (N ≥ 2 joints): measured q, q̇, q̈ → τ
        k = n_raw // n_out if n_out >= 2 and n_raw % n_out == 0 else 0
        fields, target = (("q", "qd", "qdd")[:k] if 1 <= k <= 3 else None), "tau"
    if fields is None:
        return None, None, None, None
    names = [f"{f}{j}" for f in fields for j in range(1, n_out + 1)]
    units = [_UNITS[f] for f in fields for _ in range(n_out)]
    lag = int(getattr(model, "history_lag", 1))  # RLWPR: x_i(n) − x_i(n−L) (rlwpr.md §1b)
    for i in getattr(model, "input_history", ()):
        names.append(f"Δ{names[i]}" if lag == 1 else f"Δ{lag}{names[i]}")
        units.append(f"{units[i]} per sample" if lag == 1 else f"{units[i]} per {lag} samples")
    return names, units, target + "{j}", "N m"


def run(args: argparse.Namespace) -> int:
    """Print the rules (and write the requested files); returns the exit code."""
    from rlwpr import load
    from rlwpr.fuzzy import format_table, plot_rules, rule_table, rule_texts, to_fis, to_fll

    try:
        for opt in ("fis", "fll", "plot"):
            if getattr(args, opt):
                output_file(getattr(args, opt), f"--{opt}")
        labels = _split(args.labels)
        if labels is not None and len(labels) < 2:
            raise UsageError(f"--labels {args.labels}: give at least two labels, e.g. "
                             "LOW,HIGH or LOW,MID,HIGH (one label would name every "
                             "membership the same)")
        model = load(input_file(args.model, "model"))
        if not hasattr(model, "rules"):
            raise UsageError(f"{args.model} holds an {type(model).__name__} model, which has "
                             "no fuzzy rules (only the receptive-field networks LWPR, RFWR "
                             "and RLWPR do); 'rlwpr evaluate' works on it")
        if not 0 <= args.output < model.n_out:
            raise UsageError(f"--output {args.output}: the model has {model.n_out} output(s), "
                             f"0 to {model.n_out - 1}")
        names, units, out_name, out_unit = default_names(model)
        conventional = args.names is None and names is not None
        if args.names is not None:
            names, units = _split(args.names), None
        if args.units is not None:
            units = _split(args.units)
        if out_name is not None:
            out_name = out_name.format(j=args.output + 1)
        rb = model.rules(output=args.output, input_names=names,
                         output_name=args.output_name or out_name,
                         input_units=units,
                         output_unit=args.output_unit or out_unit or "")
        full = args.all
        top = args.top if args.top is not None else (None if full else SUMMARY_RULES)
        shown = rb.top(top)
        kind = type(model).__name__
        print(f"{kind} {args.model}: output {args.output} ({rb.output_name}), {rb.n_rules} rules "
              f"(of {model.num_rfs[args.output]} receptive fields; untrustworthy ones are "
              f"not rules); showing {shown.n_rules} with the most data support"
              + ("" if full else ", each with only the inputs it constrains and its "
                 f"{SUMMARY_TERMS} largest consequent terms (--all: everything)"))
        if conventional:
            print(f"inputs named after the fields rlwpr train uses for {model.n_in} inputs "
                  "(--names to rename)")
        if rb.is_recurrent:
            what = ("the rule's own output i steps back (the network's where the rule did not "
                    "fire)" if rb.recurrence == "local" else "the network's output i steps back")
            print(f"recurrent terms: {'ρ' if rb.recurrence == 'local' else rb.output_name}"
                  f"[t-i] is {what}")
        if args.table:
            print(format_table(rule_table(shown, labels=labels)))
        else:
            texts = rule_texts(shown, labels=labels, precision=args.precision,
                               only_constrained=not full,
                               max_terms=None if full else SUMMARY_TERMS)
            for k, text in enumerate(texts):
                print(f"R{k + 1} (RF {shown.index[k]}): {text}")
        if args.fis:
            to_fis(rb, path=args.fis, recurrent=args.recurrent)
            print(f"wrote {args.fis} (all {rb.n_rules} rules)")
        if args.fll:
            to_fll(rb, path=args.fll, recurrent=args.recurrent)
            print(f"wrote {args.fll} (all {rb.n_rules} rules)")
        if args.plot:
            try:
                plot_rules(shown, args.plot, ranges=rb.extra["input_range"],
                           title=f"{kind} {args.model}, output {rb.output_name}: the "
                                 f"{shown.n_rules} rules with the most data support")
            except ModuleNotFoundError:
                print("matplotlib is not installed: no plot (pip install 'rlwpr[plot]')",
                      file=sys.stderr)
                return 2
            print(f"wrote {args.plot} ({shown.n_rules} rules)")
    except (ValueError, TypeError, OSError) as exc:
        print(f"rlwpr rules: error: {exc}", file=sys.stderr)
        return 2
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``rules`` subcommand."""
    p = subparsers.add_parser("rules", help="print a saved model's fuzzy (TSK) rules",
                              description=plain_help(__doc__),
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", metavar="MODEL_FILE", help="a model saved with model.save(path)")
    p.add_argument("--output", type=int_range(0, 10**6), default=0, metavar="J",
                   help="output index, from 0 (default 0)")
    p.add_argument("--top", type=int_range(1, 10**9), default=None, metavar="N",
                   help=f"show the N rules with the most data (default {SUMMARY_RULES}; all "
                        "with --all)")
    p.add_argument("--all", action="store_true",
                   help="every rule in full: all memberships and consequent terms")
    p.add_argument("--labels", default=None, metavar="L1,L2,...",
                   help="linguistic labels evenly spread over each input's range, e.g. "
                        "LOW,MID,HIGH")
    p.add_argument("--names", default=None, metavar="N1,N2,...", help="input names")
    p.add_argument("--units", default=None, metavar="U1,U2,...", help="input units")
    p.add_argument("--output-name", default=None, help="output name")
    p.add_argument("--output-unit", default=None, help="output unit")
    p.add_argument("--table", action="store_true", help="print a table instead of sentences")
    p.add_argument("--precision", type=int_range(1, 17), default=3,
                   help="significant digits, 1 to 17 (default 3)")
    p.add_argument("--fis", default=None, metavar="PATH", help="also write MATLAB .fis")
    p.add_argument("--fll", default=None, metavar="PATH", help="also write fuzzylite .fll")
    p.add_argument("--recurrent", default=None, choices=["inputs", "drop"],
                   help="how to export recurrent terms (see rlwpr.fuzzy.fis)")
    p.add_argument("--plot", default=None, metavar="PATH", help="also write a PNG")
    p.set_defaults(func=run)
