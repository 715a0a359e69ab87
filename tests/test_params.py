"""The parameter table (rlwpr._params): the networks validate through it, the
scikit-learn wrappers share its defaults, docs/parameters.md is generated from it."""

from __future__ import annotations

import inspect
import math
from pathlib import Path

import numpy as np
import pytest

from rlwpr import LWPR, RFWR, RLWPR, _params
from rlwpr import network as network_mod
from rlwpr import recurrent as recurrent_mod

ROOT = Path(__file__).resolve().parents[1]
CLASSES = (LWPR, RFWR, RLWPR)


def test_docs_page_is_generated_from_the_table():
    page = (ROOT / "docs" / "parameters.md").read_text(encoding="utf-8")
    assert page == _params.markdown(), (
        "docs/parameters.md differs from the table: run "
        "python -c \"import rlwpr._params as p; p.write_markdown('docs/parameters.md')\"")
    for cls in CLASSES:  # every parameter of every class is on the page
        for name in cls._PARAMETERS:
            assert f"| `{name}` |" in page


@pytest.mark.parametrize("cls", CLASSES)
def test_each_class_table_gives_its_defaults(cls):
    assert cls._DEFAULTS == {k: p.default for k, p in cls._PARAMETERS.items()}
    got = cls(2, 1).params
    for name, par in cls._PARAMETERS.items():
        if name not in ("norm_in", "norm_out"):  # reported as in use ([1, 1])
            assert got[name] == par.default, name
    # the two tables are really merged: RLWPR has no linear part, RFWR has init_P
    assert ("linear" in cls._PARAMETERS) == (cls is not RLWPR)
    assert ("init_P" in cls._PARAMETERS) == (cls is not LWPR)
    assert RLWPR._DEFAULTS["template_projections"] is False
    assert LWPR._DEFAULTS["template_projections"] is True


def test_option_names_are_the_kernels_names():
    """The table's choices are exactly the names the packing maps to kernel ids."""
    pairs = [(_params.BASE["kernel"], network_mod._KERNELS),
             (_params.BASE["prune_rule"], network_mod._PRUNE_RULES),
             (_params.BASE["lookup"], network_mod._LOOKUPS),
             (_params.RECURRENT["recurrence"], recurrent_mod._RECURRENCE),
             (_params.RECURRENT["reg_schedule"], recurrent_mod._SCHEDULE),
             (_params.RECURRENT["local_model"], recurrent_mod._LOCAL_MODELS)]
    for par, ids in pairs:
        assert set(par.constraint.choices) == set(ids)
        assert par.default in ids


def _cases(par):
    """(value, accepted?) pairs at and beyond the bounds the table declares."""
    c = par.constraint
    if isinstance(c, _params.Real):
        out = [("x", False), (True, False), (math.nan, False), (math.inf, False),
               (None, c.none)]
        if c.lo is not None:
            out += [(c.lo, not c.lo_open), (c.lo - 1.0, False), (np.nextafter(c.lo, -1), False)]
        if c.hi is not None:
            out += [(c.hi, not c.hi_open), (c.hi + 1.0, False),
                    (np.nextafter(c.hi, 2 * c.hi + 1), False)]
        return out
    if isinstance(c, _params.Integer):
        out = [(c.lo, True), (c.lo - 1, False), (float(c.lo), False), (True, False),
               (None, c.none), ("1", False)]
        if c.hi is not None:
            out += [(c.hi, True), (c.hi + 1, False)]
        return out
    if isinstance(c, _params.Boolean):
        return [(True, True), (False, True), (np.bool_(True), True), (1, False), (None, False),
                ("True", False)]
    if isinstance(c, _params.Options):
        return [*((name, True) for name in c.choices), ("nope", False), (["full"], False),
                (None, False), (1, False)]
    return []  # arrays: checked against n_in / n_out (test_lwpr_api, test_bad_input)


@pytest.mark.parametrize("cls", CLASSES)
def test_networks_validate_exactly_the_table(cls):
    """Every bound of the table holds in the constructor, and a refusal names the
    parameter, says what it must be and what it got."""
    checked = 0
    for name, par in cls._PARAMETERS.items():
        for value, ok in _cases(par):
            if ok:
                cls(2, 1, **{name: value})
            else:
                exc = TypeError if isinstance(par.constraint, _params.Boolean) else ValueError
                with pytest.raises(exc, match=f"^{name} must be ") as info:
                    cls(2, 1, **{name: value})
                assert "got" in str(info.value), str(info.value)
            checked += 1
    assert checked > 5 * len([p for p in cls._PARAMETERS.values()
                              if not isinstance(p.constraint, _params.Matrix | _params.Scales)])


def test_unknown_names_list_the_known_ones():
    with pytest.raises(TypeError, match=r"unknown parameter.*for RLWPR: linear;") as info:
        RLWPR(2, 1, linear=True)
    assert "gate_margin" in str(info.value) and "lambda_rec" in str(info.value)
    with pytest.raises(TypeError, match=r"unknown parameter.*for LWPR: order"):
        LWPR(2, 1, order=2)


def test_set_lookup_checks_through_the_table():
    m = LWPR(2, 1)
    with pytest.raises(ValueError, match=r"lookup must be one of \['full', 'neighbours'\]"):
        m.set_lookup(["neighbours"])
    assert m.params["lookup"] == "full"


def test_sklearn_wrappers_share_the_table():
    sk = pytest.importorskip("rlwpr.sklearn")
    own = {"n_epochs", "random_state"}
    for est in (sk.LWPRRegressor, sk.RFWRRegressor, sk.RLWPRRegressor):
        table = est._model_class._PARAMETERS
        sig = inspect.signature(est.__init__).parameters
        for name, p in sig.items():
            if name == "self" or name in own:
                continue
            assert name in table, f"{est.__name__}.{name} is not a parameter of the network"
            if name != "init_D":  # "auto" here: from the data
                assert p.default == table[name].default, f"{est.__name__}.{name}"
        # a bad value is refused by the network's table when the model is built in fit
        X = np.linspace(0.0, 1.0, 40).reshape(-1, 1)
        with pytest.raises(ValueError, match=r"w_gen must be <= 1.0, got 2.0"):
            est(w_gen=2.0).fit(X, X[:, 0])
