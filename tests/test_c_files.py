"""Model files of the reference LWPR C library: read, predict as the library did, write.

The files in tests/data/lwpr-c/files/ were written by the library itself
(lwpr_write_binary / lwpr_write_xml after learning a stream), with the library's
own predictions on probe points (``*_expected.npz``).
"""

from __future__ import annotations

import gzip
import json
import struct
from pathlib import Path

import numpy as np
import pytest

import rlwpr
from conftest import cross
from rlwpr import LWPR, RFWR, RLWPR, load, lwpr_c
from rlwpr import _layout as L

FILES = Path(__file__).parent / "data" / "lwpr-c" / "files"
S1_BIN = FILES / "S1_cross_prune.bin"
S1_XML = FILES / "S1_cross_prune.xml"
S2_GZ = FILES / "S2_puma_project_D0.1.bin.gz"
CASES = {"S1_cross_prune.bin": "S1_cross_prune", "S1_cross_prune.xml": "S1_cross_prune",
         "S2_puma_project_D0.1.bin.gz": "S2_puma_project_D0.1"}


def _expected(fname):
    return np.load(FILES / f"{CASES[fname]}_expected.npz", allow_pickle=False)


@pytest.fixture(scope="module")
def s1():
    return load(S1_BIN)


@pytest.fixture(scope="module")
def s2():
    return load(S2_GZ)


def _max_err_over_scale(P, E):
    """max |P − E| relative to each output's largest |E| (the library's output scale)."""
    return float(np.max(np.abs(P - E) / np.abs(E).max(axis=0)))


# ----------------------------------------------------------------------------- reading
@pytest.mark.parametrize("fname", ["S1_cross_prune.bin", "S2_puma_project_D0.1.bin.gz"])
def test_binary_files_predict_what_the_library_predicted(fname, s1, s2):
    m = s1 if fname.startswith("S1") else s2
    z = _expected(fname)
    assert type(m) is LWPR and m.num_rfs == z["num_rfs"].tolist()
    for k, v in json.loads(str(z["params"])).items():
        assert m.params[k] == v, k
    for key, cut in (("pred", 0.001), ("pred_cutoff0", 0.0)):
        P = m.predict(z["probe"], cutoff=cut)
        E = z[key]
        scale = np.abs(E).max(axis=0)
        # doubles stored exactly: rounding only (elementwise relative, and against the scale)
        np.testing.assert_allclose(P, E, rtol=1e-12, atol=1e-13 * scale.max())
        assert _max_err_over_scale(P, E) < 1e-14
    _, conf = m.predict(z["probe"], return_conf=True)
    assert np.isfinite(conf).mean() > 0.5 and np.all(conf[np.isfinite(conf)] >= 0)


def test_xml_file_predicts_what_the_library_predicted_to_its_precision(s1):
    m = load(S1_XML)
    z = _expected("S1_cross_prune.xml")
    assert m.num_rfs == z["num_rfs"].tolist() == s1.num_rfs
    for key, cut in (("pred", 0.001), ("pred_cutoff0", 0.0)):
        P = m.predict(z["probe"], cutoff=cut)
        err = _max_err_over_scale(P, z[key])
        assert err < 1e-5, err
        assert err > 1e-9  # it really is the 7-digit text, not the binary file
    # the two files hold the same model: same structure, values to the text's precision
    a, b = s1.receptive_fields(), m.receptive_fields()
    assert np.array_equal(a["n_reg"], b["n_reg"]) and np.array_equal(a["trustworthy"],
                                                                      b["trustworthy"])
    np.testing.assert_allclose(b["centre"], a["centre"], rtol=1e-5, atol=1e-6)


def test_content_not_the_file_name_decides(tmp_path):
    for src, dst in ((S1_BIN, "model.npz"), (S1_XML, "model.bin"), (S2_GZ, "noext")):
        (tmp_path / dst).write_bytes(src.read_bytes())
        assert type(load(tmp_path / dst)) is LWPR
    # gzip of the XML file too
    (tmp_path / "x.gz").write_bytes(gzip.compress(S1_XML.read_bytes()))
    assert load(tmp_path / "x.gz").num_rfs == [48]


# ----------------------------------------------------------------------------- writing
def test_library_files_are_reproduced_byte_for_byte(s1, s2, tmp_path):
    """Everything the formats hold survives: our writer gives back the library's files."""
    s1.save(tmp_path / "a.bin", format="lwpr-binary")
    assert (tmp_path / "a.bin").read_bytes() == S1_BIN.read_bytes()
    s1.save(tmp_path / "a.xml", format="lwpr-xml")  # same model, the library's XML text
    assert (tmp_path / "a.xml").read_bytes() == S1_XML.read_bytes()
    load(S1_XML).save(tmp_path / "b.xml", format="lwpr-xml")
    assert (tmp_path / "b.xml").read_bytes() == S1_XML.read_bytes()
    rlwpr.save(s2, tmp_path / "c.bin", format="lwpr-binary")
    assert (tmp_path / "c.bin").read_bytes() == gzip.decompress(S2_GZ.read_bytes())


def _trained(kind, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (2500, 2))
    if kind == "diag":
        m = LWPR(2, 1, init_D=50.0, init_alpha=250.0, w_gen=0.2, prune_rule="wider")
    else:  # full metric, meta learning, bisquare kernel, two outputs, norms
        m = LWPR(2, 2, init_D=[[30.0, 5.0], [5.0, 40.0]], diag_only=False, meta=True,
                 init_alpha=100.0, kernel="bisquare", prune_rule="wider",
                 norm_in=[1.0, 2.0], norm_out=[1.0, 0.5])
        X = X * [1.0, 2.0]
    Y = cross(X / ([1.0, 2.0] if kind != "diag" else 1.0))
    Y = Y if kind == "diag" else np.column_stack([Y, 0.5 * X[:, 0] * Y])
    m.fit(X, Y, seed=seed)
    return m, X


@pytest.mark.parametrize("kind", ["diag", "full"])
def test_our_model_round_trips_through_the_c_binary_format(kind, tmp_path):
    m, X = _trained(kind)
    m.save(tmp_path / "m.bin", format="lwpr-binary")
    m2 = load(tmp_path / "m.bin")
    Xt = X[:400] + 0.01
    assert m2.num_rfs == m.num_rfs and m2.n_pruned == m.n_pruned and m2.n_data == m.n_data
    assert m2.params == m.params
    assert np.array_equal(m.predict(Xt), m2.predict(Xt))
    assert np.array_equal(m.predict(Xt, return_conf=True)[1], m2.predict(Xt, return_conf=True)[1])
    a, b = m._state(), m2._state()
    assert np.array_equal(a["G"], b["G"]) and np.array_equal(a["prm"], b["prm"])
    keep = np.ones(a["F"].shape[2], bool)
    keep[L.F_NSEEN] = False  # rlwpr's own per-RF count is not in the C format
    assert np.array_equal(a["F"][:, :, keep], b["F"][:, :, keep])
    assert np.array_equal(np.delete(a["S"], L.S_PREV_WIN, 1), np.delete(b["S"], L.S_PREV_WIN, 1))
    # a second write is the same file, and learning continues identically
    m2.save(tmp_path / "m2.bin", format="lwpr-binary")
    assert (tmp_path / "m2.bin").read_bytes() == (tmp_path / "m.bin").read_bytes()
    Yt = m.predict(Xt) + 0.01
    for i in range(300):
        assert np.array_equal(m.update(Xt[i], Yt[i]), m2.update(Xt[i], Yt[i]))
    assert m.num_rfs == m2.num_rfs


@pytest.mark.parametrize("kind", ["diag", "full"])
def test_our_model_round_trips_through_xml_to_its_precision(kind, tmp_path):
    m, X = _trained(kind, seed=3)
    m.save(tmp_path / "m.xml", format="lwpr-xml")
    text = (tmp_path / "m.xml").read_text("ascii")
    assert text.startswith("<?xml version='1.0' encoding='US-ASCII' ?>\n<LWPR nIn='2'")
    m2 = load(tmp_path / "m.xml")
    assert m2.num_rfs == m.num_rfs
    P, P2 = m.predict(X[:400]), m2.predict(X[:400])
    assert _max_err_over_scale(P2, P) < 1e-5


def test_learning_continues_after_loading_a_library_file(s1, tmp_path):
    rng = np.random.default_rng(7)
    grid = np.stack(np.meshgrid(np.linspace(-1, 1, 41), np.linspace(-1, 1, 41)), -1).reshape(-1, 2)
    m = load(S1_BIN)
    mse0 = float(np.mean((m.predict(grid)[:, 0] - cross(grid)) ** 2))
    X = rng.uniform(-1, 1, (3000, 2))
    m.partial_fit(X, cross(X))
    assert m.n_data == 8000 + 3000 and all(np.isfinite(m._F).ravel())
    mse1 = float(np.mean((m.predict(grid)[:, 0] - cross(grid)) ** 2))
    assert mse1 < 1.2 * mse0 and mse1 < 0.01  # keeps (or improves) the library's fit
    # it learned since loading: the file's information-only fields are no longer written
    m.save(tmp_path / "after.bin", format="lwpr-binary")
    cm = lwpr_c.parse_binary((tmp_path / "after.bin").read_bytes())
    assert cm.name is None and np.all(cm.fields["mean_x"] == 0) and cm.n_data == 11000
    assert np.array_equal(load(tmp_path / "after.bin").predict(grid), m.predict(grid))
    mx = load(S1_XML)  # the 7-digit model learns on as well
    mx.partial_fit(X[:1000], cross(X[:1000]))
    assert mx.n_data == 9000 and np.isfinite(mx._F).all()
    assert float(np.mean((mx.predict(grid)[:, 0] - cross(grid)) ** 2)) < 1.2 * mse0


def test_learning_continues_on_the_18d_library_model(s2):
    z = _expected("S2_puma_project_D0.1.bin.gz")
    m = load(S2_GZ)
    P0 = m.predict(z["probe"])
    for i in range(200):  # in-distribution samples: the library's own predictions
        y = m.update(z["probe"][i], P0[i])
        assert np.all(np.isfinite(y))
    assert m.n_data == 2200 and all(a >= b for a, b in zip(m.num_rfs, z["num_rfs"], strict=True))
    err = np.abs(m.predict(z["probe"]) - P0) / np.abs(P0).max(axis=0)
    assert np.isfinite(err).all() and np.median(err) < 0.05


@pytest.mark.parametrize("model, what", [
    (lambda: RFWR(2, 1), "RFWR"),
    (lambda: RLWPR(2, 1), "RLWPR"),
    (lambda: LWPR(2, 1, prune_rule="wider", w_cutoff=0.01), "w_cutoff"),
    (lambda: LWPR(2, 1, prune_rule="narrower"), "prune_rule"),
    (lambda: LWPR(2, 1, prune_rule="wider", max_rfs=10), "max_rfs"),
    (lambda: LWPR(2, 1, prune_rule="wider", add_projections=False), "add_projections"),
    (lambda: LWPR(2, 1, prune_rule="wider", lookup="neighbours"), "lookup"),
])
@pytest.mark.parametrize("fmt", ["lwpr-binary", "lwpr-xml"])
def test_saving_what_the_c_format_cannot_hold_is_refused(model, what, fmt, tmp_path):
    m = model()
    with pytest.raises(ValueError, match=what):
        m.save(tmp_path / "x", format=fmt)
    assert not (tmp_path / "x").exists()


def test_unknown_save_format(tmp_path):
    with pytest.raises(ValueError, match="format must be one of"):
        LWPR(2, 1).save(tmp_path / "x", format="lwpr")


# ----------------------------------------------------------------------------- robustness
def _parse(data):
    return lwpr_c.parse_bytes(bytes(data))


def test_truncated_binary_at_every_offset_is_a_clear_error(tmp_path):
    data = S1_BIN.read_bytes()
    cuts = list(range(0, 600)) + list(range(600, len(data), 37)) + [len(data) - 1]
    for cut in cuts:
        with pytest.raises(ValueError, match=r"truncated|not an LWPR|expected b'"):
            _parse(data[:cut])
    (tmp_path / "t.bin").write_bytes(data[:5000])
    with pytest.raises(ValueError, match=r"t\.bin.*truncated LWPR C binary file"):
        load(tmp_path / "t.bin")
    with pytest.raises(ValueError, match="unexpected bytes after the end marker"):
        _parse(data + b"\0")


def test_truncated_or_corrupt_gzip_is_a_clear_error():
    data = S2_GZ.read_bytes()
    for cut in (2, 10, 100, 5000, len(data) // 2, len(data) - 4):
        with pytest.raises(ValueError, match=r"gzip|truncated"):
            _parse(data[:cut])
    bad = bytearray(data)
    bad[len(bad) // 2] ^= 0xFF
    with pytest.raises(ValueError, match=r"gzip|corrupt|inconsistent|truncated"):
        _parse(bad)
    with pytest.raises(ValueError, match="holds no LWPR"):
        _parse(gzip.compress(b"hello world"))


def test_gzip_bomb_is_refused(monkeypatch):
    monkeypatch.setattr(lwpr_c, "GZIP_FLOOR", 1 << 20)
    bomb = gzip.compress(b"LWPR" + bytes(50 << 20), compresslevel=9)
    assert len(bomb) < 100_000
    with pytest.raises(ValueError, match="decompresses to more than"):
        _parse(bomb)


# offsets of the structural fields of S1_cross_prune.bin (nIn 2, nOut 1, name "ref")
_HDR = {"magic": 0, "version": 4, "nIn": 8, "nOut": 12, "kernel": 16, "name length": 20}
_SUBM = 267  # 'SUBM', dim, numRFS, n_pruned, then the first '[RF]' and its nReg


def _int_at(data, off, value):
    b = bytearray(data)
    b[off:off + 4] = struct.pack("<i", value)
    return bytes(b)


def test_structural_fields_are_checked():
    data = S1_BIN.read_bytes()
    assert data[_SUBM:_SUBM + 4] == b"SUBM" and data[_SUBM + 16:_SUBM + 20] == b"[RF]"
    cases = [
        (_int_at(data, 4, 2), "version 2"),
        (_int_at(data, 8, 0), "nIn=0"),
        (_int_at(data, 12, -3), "nOut=-3"),
        (_int_at(data, 16, 7), "unknown kernel code 7"),
        (_int_at(data, 20, -1), "name length -1"),
        (_int_at(data, _SUBM + 4, 1), "labelled 1"),
        (_int_at(data, _SUBM + 12, -5), "n_pruned=-5"),
        (_int_at(data, _SUBM + 20, 3), "nReg=3"),
        (_int_at(data, _SUBM + 20, 0), "nReg=0"),
        (data[:_SUBM] + b"SUBX" + data[_SUBM + 4:], "expected b'SUBM'"),
        (data[:-4] + b"RPWX", "expected b'RPWL'"),
        (data.replace(b"[RF]", b"[RG]", 2), "expected b'\\[RF\\]'"),
        (struct.pack("<4s4i", b"LWPR", -1, 2 << 24, 1 << 24, 0) + data[20:], "big-endian"),
    ]
    for bad, msg in cases:
        with pytest.raises(ValueError, match=msg):
            _parse(bad)


def test_huge_declared_sizes_do_not_allocate():
    data = S1_BIN.read_bytes()
    for off in (8, 12, 20):  # nIn, nOut, name length
        with pytest.raises(ValueError, match="truncated"):
            _parse(_int_at(data, off, 2 ** 31 - 1))
    with pytest.raises(ValueError, match=r"truncated.*2147483647 RFs"):
        _parse(_int_at(data, _SUBM + 8, 2 ** 31 - 1))  # numRFS
    with pytest.raises(ValueError, match=r"truncated|expected b'\[RF\]'"):
        _parse(_int_at(data, _SUBM + 8, 49))  # one RF more than the file holds


def test_a_valid_file_that_would_need_too_much_memory_is_refused():
    """Many outputs and one with many RFs: the model's arrays (n_out × capacity × row)
    would be far larger than the file."""
    n_out, k = 20000, 2000
    rf = lwpr_c.parse_binary(S1_BIN.read_bytes()).subs[0].rfs[0]
    rf1 = {"nReg": 1}
    for name, kind in lwpr_c.RF_FIELDS:
        v = rf[name]
        rf1[name] = (v[:1, :1] if kind == "nn" else v[:1, :1] if kind == "nR"
                     else v[:1] if kind in ("n", "R") else v)
    f = {name: (np.ones((1, 1)) if kind == "nn" else np.ones(n_out) if kind == "o"
                else np.ones(1) if kind == "n" else 1 if kind == "i" else 0.5)
         for name, kind in lwpr_c.MODEL_FIELDS}
    f["meta"] = 0
    subs = [lwpr_c.CSubModel(0, [rf1] * k)] + [lwpr_c.CSubModel(0) for _ in range(n_out - 1)]
    data = lwpr_c.format_binary(lwpr_c.CModel(1, n_out, 0, None, 0, f, subs))
    assert len(data) < 2_000_000
    with pytest.raises(ValueError, match=r"would need .* MiB"):
        _parse(data)


def test_xml_declaring_a_huge_model_is_refused_before_allocating():
    """Every XML field may be left out (the library has defaults), so nIn/nOut alone decide."""
    for attrs in ("nIn='100000' nOut='1'", "nIn='1' nOut='100000000'"):
        with pytest.raises(ValueError, match="would need"):
            _parse(f"<?xml version='1.0'?><LWPR {attrs}></LWPR>".encode())
    cm, _ = _parse(b"<?xml version='1.0'?><LWPR nIn='3' nOut='1'><SubModel out_dim='0'/></LWPR>")
    assert np.array_equal(lwpr_c.to_lwpr(cm).params["init_D"], 25.0)  # the library's defaults


def test_flipped_bytes_give_a_clear_error_or_a_valid_model():
    """A flipped byte inside a double is still a readable file; anything else must be a
    ValueError, and whatever loads has a finite state."""
    data = S1_BIN.read_bytes()
    rng = np.random.default_rng(0)
    n_err = 0
    for off in rng.choice(len(data), 120, replace=False):
        bad = bytearray(data)
        bad[off] ^= 0xFF
        try:
            cm, _ = _parse(bad)
            m = lwpr_c.to_lwpr(cm)
        except ValueError:
            n_err += 1
            continue
        assert np.isfinite(m._F).all() and np.isfinite(m.predict(np.zeros(2))).all()
    assert n_err > 0


def test_inconsistent_values_are_refused():
    base = lwpr_c.parse_binary(S1_BIN.read_bytes())

    def broken(change):
        cm = lwpr_c.parse_binary(S1_BIN.read_bytes())
        change(cm)
        return lwpr_c.format_binary(cm)

    def rf(cm):
        return cm.subs[0].rfs[3]

    cases = [
        (lambda cm: rf(cm)["beta"].__setitem__(0, np.nan), "NaN or inf in beta"),
        (lambda cm: rf(cm).__setitem__("trustworthy", 2), "trustworthy=2"),
        (lambda cm: rf(cm)["D"].__setitem__((0, 0), rf(cm)["D"][0, 0] * 1.01), "D != MᵀM"),
        (lambda cm: rf(cm)["M"].__setitem__((1, 0), 0.5), "not upper triangular"),
        (lambda cm: rf(cm)["SSs2"].__setitem__(1, 0.0), "SSs2 <= 0"),
        (lambda cm: rf(cm)["lambda"].__setitem__(0, 1.5), "lambda"),
        (lambda cm: cm.fields.__setitem__("diag_only", 3), "diag_only=3"),
        (lambda cm: cm.fields["init_M"].__setitem__((0, 0), 1.0), "init_M"),
        (lambda cm: cm.fields["norm_in"].__setitem__(0, -1.0), "norm_in"),
        (lambda cm: cm.fields.__setitem__("w_gen", 2.0), "w_gen"),
    ]
    assert base.subs[0].rfs[3]["nReg"] == 2
    for change, msg in cases:
        with pytest.raises(ValueError, match=msg):
            cm, _ = _parse(broken(change))
            lwpr_c.to_lwpr(cm)


def test_foreign_files_are_refused(tmp_path):
    foreign = {
        "png": b"\x89PNG\r\n\x1a\n" + bytes(100),
        "text": b"hello, this is not a model\n",
        "empty": b"",
        "svg": b"<?xml version='1.0'?><svg xmlns='http://www.w3.org/2000/svg'/>",
        "broken_xml": b"<?xml version='1.0'?><LWPR nIn='2' nOut='1'><integer",
    }
    for name, data in foreign.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(ValueError):
            load(tmp_path / name)
    with pytest.raises(ValueError, match="root element is <svg>"):
        load(tmp_path / "svg")
    with pytest.raises(ValueError, match="malformed LWPR XML"):
        load(tmp_path / "broken_xml")


def _xml_with(old, new, count=1):
    text = S1_XML.read_text("ascii")
    assert old in text
    return text.replace(old, new, count).encode("ascii")


def test_inconsistent_xml_is_refused():
    cases = [
        (_xml_with("<vector name='mean_x' length='2'>", "<vector name='mean_x' length='3'>"),
         "length 3, must be 2"),
        (_xml_with("<matrix name='D' rows='2' columns='2'>", "<matrix name='D' rows='2' "
                   "columns='1'>"), "declared 2x1, must be 2x2"),
        (_xml_with("<SubModel out_dim='0' numRFS='48'>", "<SubModel out_dim='0' numRFS='49'>"),
         "declares numRFS=49 but holds 48"),
        (_xml_with("<SubModel out_dim='0'", "<SubModel out_dim='1'"), "out_dim=1"),
        (_xml_with("<ReceptiveField nReg='2'>", "<ReceptiveField nReg='5'>"), "nReg=5"),
        (_xml_with("<scalar name='beta0'> 6.121712e-03 </scalar>", ""), "'beta0' is missing"),
        (_xml_with(" 6.121712e-03 </scalar>", " abc </scalar>"), "could not convert"),
        (_xml_with(" 6.121712e-03 </scalar>", " nan </scalar>"), "NaN or inf in beta0"),
        (_xml_with("<integer name='trustworthy'> 1 </integer>",
                   "<integer name='trustworthy'> 1 2 </integer>"), "one integer"),
        (_xml_with("kernel='Gaussian'", "kernel='Epanechnikov'"), "unknown kernel"),
        (_xml_with("nIn='2'", "nIn='two'"), "not an integer"),
    ]
    for data, msg in cases:
        with pytest.raises(ValueError, match=msg):
            cm, _ = _parse(data)
            lwpr_c.to_lwpr(cm)


def test_xml_entities_and_doctype_are_refused():
    bomb = ("<?xml version='1.0'?>\n<!DOCTYPE LWPR [\n<!ENTITY a '1234567890'>\n"
            + "".join(f"<!ENTITY {c} '{('&' + p + ';') * 10}'>\n"
                      for p, c in zip("abcdefgh", "bcdefghi", strict=True))
            + "]>\n<LWPR nIn='1' nOut='1'><integer name='n_data'>&i;</integer></LWPR>\n")
    external = ("<?xml version='1.0'?>\n<!DOCTYPE LWPR [<!ENTITY x SYSTEM "
                "'file:///etc/passwd'>]>\n<LWPR nIn='1' nOut='1'>&x;</LWPR>\n")
    for text in (bomb, external):
        with pytest.raises(ValueError, match="DOCTYPE"):
            _parse(text.encode())
    # an undeclared entity is a parse error, not an expansion
    with pytest.raises(ValueError, match="malformed"):
        _parse(_xml_with(" 8000 </integer>", " &x; </integer>"))


def test_unknown_xml_fields_are_ignored_with_a_warning():
    data = _xml_with("<integer name='diag_only'>", "<scalar name='colour'> 1.0 </scalar>\n"
                     "\t<integer name='diag_only'>")
    with pytest.warns(UserWarning, match="unknown field 'colour'"):
        cm, _ = _parse(data)
    assert cm.n_in == 2 and len(cm.subs[0].rfs) == 48
