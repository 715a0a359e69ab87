"""The neuro-fuzzy view (tsk.md): rule extraction, the standalone TSK evaluator,
text/table/labels, the CLI, the plot, and .fis/.fll export checked with fuzzylite."""

from __future__ import annotations

import argparse
import re

import numpy as np
import pytest

from rlwpr import LWPR, RFWR, RLWPR, load
from rlwpr.fuzzy import (
    RuleBase,
    format_table,
    from_fis,
    make_partition,
    plot_rules,
    rule_table,
    rule_texts,
    similarity,
    to_fis,
    to_fll,
    tsk_predict,
    tsk_predict_sequence,
)

RTOL = 1e-10


def _data(n=3000, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 2))
    return X, np.sin(3 * X[:, :1]) * np.cos(2 * X[:, 1:])


def _rel_err(a, b):
    """max |a − b| relative to the larger magnitude (floor: 1e-3 of the data scale)."""
    scale = max(np.max(np.abs(b)), 1e-300)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-3 * scale)))


def _trajectories(n_seq=16, length=120, seed=1):
    rng = np.random.default_rng(seed)
    seqs = []
    for _ in range(n_seq):
        t = np.arange(length) * 0.1
        u = np.sin(t * rng.uniform(0.5, 1.5) + rng.uniform(0, 6))
        y = np.zeros(length)
        for i in range(length):
            y[i] = 0.5 * (y[i - 1] if i else 0.0) + u[i] + 0.2 * u[i] ** 2
        seqs.append((u[:, None], y[:, None]))
    return seqs


@pytest.fixture(scope="module")
def lwpr():
    X, Y = _data()
    return LWPR(2, 1, init_D=50.0, init_alpha=250.0, w_gen=0.2).fit(X, Y)


@pytest.fixture(scope="module")
def rfwr():
    X, Y = _data()
    return RFWR(2, 1, init_D=50.0, init_alpha=250.0, w_gen=0.2).fit(X, Y)


@pytest.fixture(scope="module", params=["local", "global", "local-rls"])
def rlwpr(request):
    rec, _, lm = request.param.partition("-")
    model = RLWPR(1, 1, order=2, recurrence=rec, local_model=lm or "pls", init_D=60.0,
                  w_gen=0.3)
    return model.fit(_trajectories(), epochs=2)


@pytest.fixture
def x_test():
    # random inputs in and around the data range, plus one far away (no rule fires)
    X = np.random.default_rng(5).uniform(-1.3, 1.3, (1500, 2))
    return np.vstack([X, [[9.0, 9.0]]])


# ----------------------------------------------------------------------------- extraction
@pytest.mark.parametrize("name", ["lwpr", "rfwr"])
def test_tsk_reproduces_feedforward_network(name, request, x_test):
    model = request.getfixturevalue(name)
    rb = model.rules()
    assert isinstance(rb, RuleBase)
    rfs = model.receptive_fields()
    assert rb.n_rules == int(rfs["trustworthy"].sum()) > 20
    assert rb.kind == type(model).__name__
    y_net = model.predict(x_test)[:, 0]
    y_tsk = tsk_predict(rb, x_test)
    assert _rel_err(y_tsk, y_net) <= RTOL
    assert y_net[-1] == 0.0 and y_tsk[-1] == 0.0  # nothing fires far away
    # also without cut-off, and with a large one
    for cut in (0.0, 0.2):
        assert _rel_err(tsk_predict(rb, x_test[:-1], cutoff=cut),
                        model.predict(x_test[:-1], cutoff=cut)[:, 0]) <= RTOL


def test_rule_parameters_are_the_rfs(lwpr):
    rb = lwpr.rules()
    rfs = lwpr.receptive_fields()
    k = rb.index
    assert np.allclose(rb.centre, rfs["centre"][k], rtol=0, atol=0)
    assert np.allclose(rb.sigma, 1 / np.sqrt(np.einsum("kii->ki", rfs["D"][k])))
    assert np.array_equal(rb.slope, rfs["slope"][k])
    assert np.array_equal(rb.n_data, rfs["n_data"][k])
    assert np.array_equal(rb.mse, rfs["mse"][k])
    assert np.all(rb.mse >= 0) and np.any(rb.mse > 0) and np.all(rb.n_data > 4)
    # a rule's firing strength is the RF activation (eq. 8)
    x = rb.centre[0] + 0.5 * rb.sigma[0]
    assert np.isclose(rb.firing_strengths(x)[0, 0], np.exp(-0.5 * 0.25 * 2))


def test_untrustworthy_rfs_are_left_out():
    X, Y = _data(40)
    model = LWPR(2, 1, init_D=50.0, w_gen=0.2).fit(X, Y)
    trust = model.receptive_fields()["trustworthy"]
    assert (~trust).any()
    rb = model.rules()
    assert rb.n_rules == trust.sum()
    assert set(rb.index) == set(np.flatnonzero(trust))
    Xt = np.random.default_rng(2).uniform(-1, 1, (300, 2))
    assert _rel_err(tsk_predict(rb, Xt), model.predict(Xt)[:, 0]) <= RTOL


def test_rlwpr_sequence_reproduced(rlwpr):
    rb = rlwpr.rules()
    assert rb.is_recurrent and rb.order == 2
    assert rb.recurrence == rlwpr._params["recurrence"]
    assert np.any(rb.beta_rec != 0)
    rng = np.random.default_rng(9)
    t = np.arange(300) * 0.1
    X = (1.1 * np.sin(0.7 * t) + 0.1 * rng.standard_normal(300))[:, None]
    fired = rb.firing_strengths(X) > rb.cutoff
    # both paths of the local recurrence happen: a rule keeps its own history,
    # and a rule starts firing and takes the network's
    assert np.any(fired[1:] & fired[:-1]) and np.any(fired[1:] & ~fired[:-1])
    for y_prev in (None, 0.4, np.array([[0.3], [-0.2]])):
        y_net = rlwpr.predict_sequence(X, y_prev=y_prev)[:, 0]
        y_tsk = tsk_predict_sequence(rb, X, y_prev=y_prev)
        assert _rel_err(y_tsk, y_net) <= RTOL
    # the recurrent terms matter: without them the outputs differ
    static = tsk_predict(RuleBase(rb.centre, rb.sigma, rb.slope, rb.intercept), X)
    assert np.max(np.abs(static - y_net)) > 1e-3
    with pytest.raises(ValueError, match="trajectory"):
        tsk_predict(rb, X)


def test_intercept_raw_is_the_uncentred_consequent(rlwpr):
    rb = rlwpr.rules()
    rho = np.array([0.3, -0.1])
    x = np.array([0.2])
    k = 0
    centred = rb.intercept[k] + rb.slope[k] @ x + rb.beta_rec[k] @ (rho - rb.beta0[k])
    raw = rb.intercept_raw[k] + rb.slope[k] @ x + rb.beta_rec[k] @ rho
    assert np.isclose(centred, raw, rtol=1e-13)


def test_multi_output_and_bad_output_index():
    X, Y = _data(2000)
    model = LWPR(2, 2, init_D=50.0, w_gen=0.2).fit(X, np.hstack([Y, X[:, :1] ** 2]))
    rb1 = model.rules(output=1)
    assert rb1.output_name == "y2"
    Xt = np.random.default_rng(3).uniform(-1, 1, (400, 2))
    assert _rel_err(tsk_predict(rb1, Xt), model.predict(Xt)[:, 1]) <= RTOL
    for bad in (2, -1, 1.0, True, "0"):
        with pytest.raises(ValueError, match="output"):
            model.rules(output=bad)


def test_full_metric_is_refused():
    X, _ = _data(2000)
    model = LWPR(2, 1, init_D=50.0, w_gen=0.2, diag_only=False).fit(X, X[:, :1] * X[:, 1:])
    D = model.receptive_fields()["D"]
    assert np.max(np.abs(D[:, 0, 1])) > 0  # really a full metric
    with pytest.raises(ValueError, match="full distance metric"):
        model.rules()
    with pytest.raises(ValueError, match="full distance metric"):
        model.to_fis()


def test_bisquare_rules_evaluate_but_do_not_export():
    X, Y = _data(2000)
    model = LWPR(2, 1, init_D=30.0, w_gen=0.2, kernel="bisquare").fit(X, Y)
    rb = model.rules()
    assert rb.kernel == "bisquare"
    Xt = np.random.default_rng(4).uniform(-1.2, 1.2, (500, 2))
    assert _rel_err(tsk_predict(rb, Xt), model.predict(Xt)[:, 0]) <= RTOL
    with pytest.raises(ValueError, match="bisquare"):
        model.to_fis()
    with pytest.raises(ValueError, match="bisquare"):
        to_fll(rb)


def test_evaluator_rejects_bad_input(lwpr):
    rb = lwpr.rules()
    with pytest.raises(ValueError, match="NaN"):
        tsk_predict(rb, [[np.nan, 0.0]])
    with pytest.raises(ValueError, match="shape"):
        tsk_predict(rb, np.zeros((3, 3)))
    with pytest.raises(TypeError):
        tsk_predict(rb, "abc")
    with pytest.raises(ValueError, match="cutoff"):
        tsk_predict(rb, np.zeros((1, 2)), cutoff=1.5)
    with pytest.raises(ValueError, match="sigma"):
        RuleBase(centre=[[0.0]], sigma=[[0.0]], slope=[[1.0]], intercept=[0.0])
    with pytest.raises(ValueError, match="shape"):
        RuleBase(centre=[[0.0, 1.0]], sigma=[[1.0]], slope=[[1.0, 0]], intercept=[0.0])
    with pytest.raises(ValueError, match="NaN"):
        RuleBase(centre=[[np.nan]], sigma=[[1.0]], slope=[[1.0]], intercept=[0.0])


def test_subset_top_and_dict_round_trip(lwpr):
    rb = lwpr.rules()
    top = rb.top(5)
    assert top.n_rules == 5
    assert np.all(np.diff(top.n_data) <= 0) and top.n_data[0] == rb.n_data.max()
    again = RuleBase.from_dict(rb.to_dict())
    X = np.random.default_rng(0).uniform(-1, 1, (100, 2))
    assert np.array_equal(again.predict(X), rb.predict(X))
    with pytest.raises(TypeError, match="unknown"):
        RuleBase.from_dict({**rb.to_dict(), "colour": 1})
    with pytest.raises(ValueError):
        rb.top(-1)


# ----------------------------------------------------------------------------- linguistic
def test_text_and_labels(lwpr):
    rb = lwpr.rules(input_names=["q1", "q2"], output_name="tau2", input_units=["rad", "rad"],
                    output_unit="Nm")
    texts = rule_texts(rb.top(3))
    assert len(texts) == 3
    pat = r"^IF q1 is near \S+ rad \(±\S+\) AND q2 is near \S+ rad \(±\S+\) THEN tau2 = "
    assert all(re.match(pat, t) for t in texts)
    assert all("Nm" in t and "[n=" in t for t in texts)
    lab = rule_texts(rb.top(3), labels="LOW,MID,HIGH")
    assert all(re.match(r"^IF q1 is (LOW|MID|HIGH) \(\d\.\d\d\) AND q2 is (LOW|MID|HIGH)", t)
               for t in lab)
    # a rule centred on a label's centre with its width matches it perfectly
    lo, hi = rb.extra["input_range"][0]
    part = make_partition(rb, ["LOW", "MID", "HIGH"])
    assert part[0]["LOW"][0] == lo and part[0]["HIGH"][0] == pytest.approx(hi, abs=1e-12)
    c, s = part[0]["MID"]
    one = RuleBase([[c, 0.0]], [[s, 1.0]], [[1.0, 0.0]], [0.0], input_names=("q1", "q2"),
                   extra={"input_range": rb.extra["input_range"]})
    assert "q1 is MID (1.00)" in rule_texts(one, labels=["LOW", "MID", "HIGH"])[0]
    # user-given sets, per input
    sets = {"q1": {"NEG": (-1.0, 0.3), "POS": (1.0, 0.3)}, "q2": {"ANY": (0.0, 5.0)}}
    t = rule_texts(one, labels=sets)[0]
    assert "q2 is ANY" in t and re.search(r"q1 is (NEG|POS)", t)


def test_similarity_properties():
    assert similarity(0.0, 1.0, 0.0, 1.0) == pytest.approx(1.0)
    assert similarity(0.0, 1.0, 10.0, 1.0) < 1e-6
    assert similarity(0.0, 1.0, 1.0, 1.0) == pytest.approx(similarity(1.0, 1.0, 0.0, 1.0))
    assert similarity(0.0, 1.0, 0.5, 1.0) > similarity(0.0, 1.0, 1.0, 1.0)


def test_labels_bad_input(lwpr):
    rb = lwpr.rules()
    with pytest.raises(ValueError, match="distinct"):
        rule_texts(rb, labels=["LOW", "LOW"])
    with pytest.raises(ValueError, match="sigma"):
        rule_texts(rb, labels={"LOW": (0.0, -1.0)})
    with pytest.raises(ValueError, match="centre, sigma"):
        rule_texts(rb, labels={"LOW": "x"})
    with pytest.raises(ValueError, match="no labels given"):
        rule_texts(rb, labels={"x1": {"A": (0.0, 1.0)}})
    with pytest.raises(TypeError):
        rule_texts(rb, labels=123)
    with pytest.raises(ValueError, match="input names"):
        lwpr.rules(input_names=["a"])


def test_table(lwpr):
    rb = lwpr.rules().top(4)
    rows = rule_table(rb, labels=["LOW", "HIGH"])
    assert len(rows) == 4 and rows[0]["rule"] == 1
    assert rows[0]["x1.label"] in ("LOW", "HIGH") and 0 <= rows[0]["x1.sim"] <= 1
    assert rows[0]["x2.slope"] == rb.slope[0, 1] and rows[0]["n_data"] == rb.n_data[0]
    text = format_table(rows)
    lines = text.splitlines()
    assert len(lines) == 6 and "x1.centre" in lines[0] and set(lines[1]) <= {"-", " "}


def test_recurrent_text(rlwpr):
    rb = rlwpr.rules()
    t = rule_texts(rb)[0]
    sym = "ρ" if rb.recurrence == "local" else "y"
    assert f"·{sym}[t-1]" in t and f"·{sym}[t-2]" in t


# ----------------------------------------------------------------------------- CLI, plot
def _cli(argv):
    from rlwpr.commands import rules as cmd

    parser = argparse.ArgumentParser(prog="rlwpr")
    cmd.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_prints_top_rules(lwpr, tmp_path, capsys):
    path = tmp_path / "m.npz"
    lwpr.save(path)
    fis = tmp_path / "m.fis"
    rc = _cli(["rules", str(path), "--top", "3", "--labels", "LOW,MID,HIGH", "--names", "q1,q2",
               "--fis", str(fis), "--all"])
    out = capsys.readouterr().out
    assert rc == 0
    lines = [s for s in out.splitlines() if s.startswith("R")]
    assert len(lines) == 3
    assert all(re.search(r"IF q1 is (LOW|MID|HIGH) \(\d\.\d\d\) AND q2 is", s) for s in lines)
    top = lwpr.rules().top(3)
    assert f"(RF {top.index[0]})" in lines[0]
    assert from_fis(fis.read_text()).n_rules == lwpr.rules().n_rules
    rc = _cli(["rules", str(path), "--table", "--top", "2"])
    out = capsys.readouterr().out
    assert rc == 0 and "x1.centre" in out
    assert _cli(["rules", str(path), "--output", "3"]) == 2
    assert "the model has 1 output(s)" in capsys.readouterr().err
    assert _cli(["rules", str(path), "--names", "a,b,c"]) == 2
    assert _cli(["rules", str(tmp_path / "missing.npz")]) == 2
    assert load(path).num_rfs == lwpr.num_rfs


def test_plot(lwpr, tmp_path):
    pytest.importorskip("matplotlib")
    p2 = plot_rules(lwpr.rules().top(12), tmp_path / "rules2d.png")
    X = np.linspace(-1, 1, 2000)[:, None]
    m1 = LWPR(1, 1, init_D=20.0, w_gen=0.2).fit(X, np.abs(X))
    p1 = plot_rules(m1.rules(input_names=["q"]), tmp_path / "rules1d.png", title="|q|")
    for p in (p1, p2):
        data = open(p, "rb").read()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


# ----------------------------------------------------------------------------- fis / fll
@pytest.fixture(scope="module")
def fl():
    """pyfuzzylite (a test-only dependency)."""
    return pytest.importorskip("fuzzylite")


def _run_engine(engine, X):
    out = np.empty(X.shape[0])
    for i, x in enumerate(X):
        for v, xi in zip(engine.input_variables, x, strict=True):
            v.value = float(xi)
        engine.process()
        out[i] = engine.output_variables[0].value
    return out


def _engine_from_fis(fl, text):
    """A fuzzylite Engine built from .fis text with MATLAB's meaning of each field
    (pyfuzzylite 7 has no FisImporter): gaussmf [sigma c], linear [a_1 .. a_n a_0],
    rule lines 'i_1 .. i_n, o (w) : 1' with 0 = input not in the premise."""
    sections = dict(re.findall(r"\[(\w+)\]\n(.*?)(?=\n\[|\Z)", text, re.S))
    kv = {s: dict(line.split("=", 1) for line in body.strip().splitlines())
          for s, body in sections.items() if s != "Rules"}
    assert kv["System"]["Type"] == "'sugeno'" and kv["System"]["AndMethod"] == "'prod'"
    assert kv["System"]["DefuzzMethod"] == "'wtaver'"
    engine = fl.Engine("fis")
    n_in = int(kv["System"]["NumInputs"])
    for i in range(n_in):
        d = kv[f"Input{i + 1}"]
        lo, hi = map(float, d["Range"].strip("[]").split())
        var = fl.InputVariable(d["Name"].strip("'"), lo, hi)
        for k in range(int(d["NumMFs"])):
            name, typ, params = re.match(r"'(\w+)':'(\w+)',\[(.*)\]", d[f"MF{k + 1}"]).groups()
            p = [float(t) for t in params.split()]
            var.terms.append(fl.Gaussian(name, p[1], p[0]) if typ == "gaussmf"
                             else fl.Trapezoid(name, *p))
        engine.input_variables.append(var)
    d = kv["Output1"]
    out = fl.OutputVariable(d["Name"].strip("'"), *map(float, d["Range"].strip("[]").split()))
    out.defuzzifier = fl.WeightedAverage("TakagiSugeno")
    for k in range(int(d["NumMFs"])):
        name, typ, params = re.match(r"'(\w+)':'(\w+)',\[(.*)\]", d[f"MF{k + 1}"]).groups()
        assert typ == "linear"
        out.terms.append(fl.Linear(name, [float(t) for t in params.split()], engine))
    engine.output_variables.append(out)
    block = fl.RuleBlock("rules", conjunction=fl.AlgebraicProduct(), activation=fl.General())
    for line in sections["Rules"].strip().splitlines():
        ante, rest = line.split(",")
        idx = [int(t) for t in ante.split()]
        o = int(rest.split("(")[0])
        prem = " and ".join(f"{engine.input_variables[i].name} is "
                            f"{engine.input_variables[i].terms[a - 1].name}"
                            for i, a in enumerate(idx) if a > 0)
        block.rules.append(fl.Rule.create(f"if {prem} then {out.name} is "
                                          f"{out.terms[o - 1].name}", engine))
    engine.rule_blocks.append(block)
    return engine


@pytest.fixture
def exact_fuzzylite(fl):
    """fuzzylite ignores activations below its abs_tolerance (1e-5): set it to 0
    to compare with the network at cutoff 0, and restore it afterwards."""
    old = fl.lib.abs_tolerance
    fl.lib.abs_tolerance = 0.0
    yield
    fl.lib.abs_tolerance = old


@pytest.mark.parametrize("name", ["lwpr", "rfwr"])
def test_fll_agrees_with_network(name, request, fl):
    model = request.getfixturevalue(name)
    X = np.random.default_rng(6).uniform(-1.4, 1.4, (200, 2))  # partly outside the ranges
    text = to_fll(model)
    assert text.count("lock-range: false") == 3
    engine = fl.FllImporter().from_string(text)
    tol = fl.lib.abs_tolerance  # fuzzylite's own cut-off on activation degrees (1e-5)
    y_fl = _run_engine(engine, X)
    y_net = model.predict(X, cutoff=tol)[:, 0]
    # where no rule fires fuzzylite says nan (its default), the network 0
    none = model.rules().firing_strengths(X).max(axis=1) <= tol
    assert none.any() and not none.all()
    assert np.array_equal(np.isnan(y_fl), none) and np.all(y_net[none] == 0.0)
    assert _rel_err(y_fl[~none], y_net[~none]) <= 1e-9


def test_fis_agrees_with_network_in_fuzzylite(lwpr, fl, exact_fuzzylite, tmp_path):
    path = tmp_path / "lwpr.fis"
    text = lwpr.to_fis(path=path)
    assert path.read_text() == text
    engine = _engine_from_fis(fl, text)
    assert len(engine.rule_blocks[0].rules) == lwpr.rules().n_rules
    X = np.random.default_rng(7).uniform(-1.2, 1.2, (150, 2))
    assert _rel_err(_run_engine(engine, X), lwpr.predict(X, cutoff=0.0)[:, 0]) <= 1e-9


def test_fis_round_trip(rfwr):
    text = to_fis(rfwr, input_names=["a", "b"], output_name="out")
    rb = from_fis(text, cutoff=0.001)
    assert rb.input_names == ("a", "b") and rb.output_name == "out"
    X = np.random.default_rng(8).uniform(-1.2, 1.2, (800, 2))
    assert _rel_err(rb.predict(X), rfwr.predict(X)[:, 0]) <= RTOL
    assert _rel_err(from_fis(text).predict(X), rfwr.predict(X, cutoff=0.0)[:, 0]) <= RTOL


def test_recurrent_export(rlwpr, fl):
    rb = rlwpr.rules()
    t = np.arange(200) * 0.1
    X = (1.1 * np.sin(0.7 * t))[:, None]
    if rb.recurrence == "local":
        with pytest.raises(ValueError, match="recurrent='inputs'"):
            rlwpr.to_fis()
        text = rlwpr.to_fis(recurrent="drop")
        assert "NumInputs=1" in text
        static = from_fis(text, cutoff=rb.cutoff)
        assert _rel_err(static.predict(X), tsk_predict(
            RuleBase(rb.centre, rb.sigma, rb.slope, rb.intercept), X)) <= RTOL
        assert "NumInputs=3" in rlwpr.to_fis(recurrent="inputs")
        return
    # global recurrence: exact, with the previous outputs as inputs y_prev1, y_prev2 —
    # inside the box of the inputs learned from (the network clips into it, outside="clip";
    # the .fis / .fll exports carry no box)
    X = np.clip(X, *rlwpr.input_box)
    text = rlwpr.to_fis()
    assert "Name='y_prev1'" in text and "Name='y_prev2'" in text
    y = rlwpr.predict_sequence(X, cutoff=fl.lib.abs_tolerance)[:, 0]
    prev = np.column_stack([np.r_[0.0, y[:-1]], np.r_[0.0, 0.0, y[:-2]]])
    engine = fl.FllImporter().from_string(to_fll(rlwpr))
    assert _rel_err(_run_engine(engine, np.hstack([X, prev])), y) <= 1e-9
    back = from_fis(text, cutoff=rb.cutoff)
    assert back.is_recurrent and back.recurrence == "global"
    assert _rel_err(back.predict_sequence(X), rlwpr.predict_sequence(X)[:, 0]) <= RTOL


def test_fuzzylite_default_when_no_rule_fires(lwpr, fl):
    engine = fl.FllImporter().from_string(to_fll(lwpr))
    far = np.array([[50.0, 50.0]])
    assert np.isnan(_run_engine(engine, far)[0])  # fuzzylite: nan
    assert lwpr.predict(far)[0, 0] == 0.0  # the network (and tsk_predict): 0


def test_from_fis_bad_input():
    good = to_fis(RuleBase([[0.0]], [[1.0]], [[2.0]], [1.0]))
    assert from_fis(good).n_rules == 1
    with pytest.raises(ValueError, match="Sugeno"):
        from_fis(good.replace("'sugeno'", "'mamdani'"))
    with pytest.raises(ValueError, match="AndMethod"):
        from_fis(good.replace("AndMethod='prod'", "AndMethod='min'"))
    with pytest.raises(ValueError, match="gaussmf"):
        from_fis(good.replace("gaussmf',[1 0]", "trimf',[-1 0 1]"))
    with pytest.raises(ValueError, match="weights"):
        from_fis(good.replace("(1) : 1", "(0.5) : 1"))
    with pytest.raises(ValueError, match="required"):
        from_fis("[System]\nType='sugeno'\n")
    with pytest.raises(ValueError, match="output"):
        from_fis(good, output=1)
    with pytest.raises(TypeError):
        from_fis(b"bytes")
    with pytest.raises(ValueError, match="identifier"):
        to_fis(RuleBase([[0.0]], [[1.0]], [[2.0]], [1.0], input_names=("my input",)))
