"""The neuro-fuzzy view of LWPR / RFWR / RLWPR networks (docs/fuzzy.md; seed paper §III-B).

Every trustworthy receptive field of one output is a first-order Takagi-Sugeno-Kang
rule with Gaussian memberships, product AND and weighted-average
defuzzification, so a trained network *is* a fuzzy rule base, and rules can be
turned back into a network:

* :func:`extract_rules` (``model.rules(output=j)``) → :class:`RuleBase`;
* :func:`tsk_predict`, :func:`tsk_predict_sequence`: a standalone TSK
  evaluator that reproduces the network;
* :func:`rule_texts`, :func:`rule_table`, :func:`format_table`,
  :func:`make_partition`, :func:`constrained`: rules as text and tables, with
  linguistic labels, in full or as a summary of the inputs a rule constrains;
* :func:`to_fis` (``model.to_fis``), :func:`from_fis`, :func:`to_fll`: MATLAB
  ``.fis`` and fuzzylite ``.fll`` export, ``.fis`` import;
* :func:`from_rules` (``rlwpr.from_rules``): build or seed a network from rules;
* :func:`plot_rules`: memberships and consequents as a PNG (needs matplotlib).

Only numpy is needed (matplotlib for the plot only).
"""

from __future__ import annotations

from .fis import from_fis, rule_base_to_fis, to_fis, to_fll
from .linguistic import (
    best_label,
    constrained,
    even_partition,
    format_table,
    make_partition,
    rule_table,
    rule_texts,
    similarity,
)
from .plot import plot_rules
from .rules import RuleBase, extract_rules
from .seed import from_rules
from .tsk import firing_strengths, tsk_predict, tsk_predict_sequence

__all__ = [
    "RuleBase",
    "best_label",
    "constrained",
    "even_partition",
    "extract_rules",
    "firing_strengths",
    "format_table",
    "from_fis",
    "from_rules",
    "make_partition",
    "plot_rules",
    "rule_base_to_fis",
    "rule_table",
    "rule_texts",
    "similarity",
    "to_fis",
    "to_fll",
    "tsk_predict",
    "tsk_predict_sequence",
]
