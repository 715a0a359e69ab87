"""Hostile ROS bags and hostile URDFs inside the input contract: each case gives one clear
``ValueError`` (the CLI: one stderr line, exit 2, nothing written) or a valid result;
never another exception, a hang, or a file left behind. The counts are printed."""
from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from rlwpr.cli import main

_SLOW_CASE = 10.0  # seconds: far above any case here (they take milliseconds)


def _report(what, n, errors, valid):
    print(f"\n{what}: {n} cases, {errors} clean errors, {valid} valid, "
          f"{n - errors - valid} anything else")


# ------------------------------------------------------------------------ ROS bags
def _states(n=120, n_j=2):
    t = np.arange(n) / 100.0
    w = np.linspace(0.7, 1.6, n_j)
    q = np.sin(w * t[:, None])
    qd = w * np.cos(w * t[:, None])
    return t, q, qd, 3 * np.sin(q) + 0.5 * qd


def _bag(path, ros2=False, n=120, names=None, q=None, stamps=None, msgtype="JointState",
         messages=True):
    """A bag of sensor_msgs/JointState (or std_msgs/String) on /joint_states; ``names`` /
    ``q`` / ``stamps`` (header stamps; record times stay monotonic) override per message
    (callables of the message index)."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    ser = store.serialize_cdr if ros2 else store.serialize_ros1
    t, q0, qd, tau = _states(n)
    if ros2:
        from rosbags.rosbag2 import Writer
        writer = Writer(path, version=9)
    else:
        from rosbags.rosbag1 import Writer
        writer = Writer(path)
    JS = store.types["sensor_msgs/msg/JointState"]
    Str = store.types["std_msgs/msg/String"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    with writer as w:
        typ = JS if msgtype == "JointState" else Str
        conn = w.add_connection("/joint_states", typ.__msgtype__, typestore=store)
        for i in range(n if messages else 0):
            rec = round(t[i] * 1e9) + 1_700_000_000 * 10**9  # the bag's record time
            ns = (stamps(i) + 1_700_000_000 * 10**9) if stamps else rec  # header.stamp
            if typ is Str:
                w.write(conn, rec, ser(Str(data=f"m{i}"), Str.__msgtype__))
                continue
            stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
            header = (Header(stamp=stamp, frame_id="") if ros2 else
                      Header(seq=i, stamp=stamp, frame_id=""))
            nm = names(i) if names else ["j1", "j2"]
            pos = np.asarray(q(i) if q else q0[i], dtype=np.float64)
            k = len(pos)
            msg = JS(header=header, name=nm, position=pos, velocity=np.resize(qd[i], k),
                     effort=np.resize(tau[i], k))
            w.write(conn, rec, ser(msg, JS.__msgtype__))
    return str(path)


def _bag_cases(tmp):
    """(label, path) of every hostile bag; writes them under ``tmp``."""
    rng = np.random.default_rng(27)
    cases = [("valid ROS 1", _bag(tmp / "ok.bag")), ("valid ROS 2", _bag(tmp / "ok2", ros2=True))]
    raw = (tmp / "ok.bag").read_bytes()
    for k, c in enumerate(np.linspace(0, len(raw) - 1, 12).astype(int)):
        (tmp / f"trunc{k}.bag").write_bytes(raw[:c])
        cases.append((f"ROS 1 truncated at {c}", str(tmp / f"trunc{k}.bag")))
    for k in range(16):
        b = bytearray(raw)
        for at in rng.integers(len(b), size=1 + k % 4):
            b[at] ^= 1 << int(rng.integers(8))
        (tmp / f"flip{k}.bag").write_bytes(bytes(b))
        cases.append((f"ROS 1 bytes flipped ({k})", str(tmp / f"flip{k}.bag")))
    db3 = next(f for f in os.listdir(tmp / "ok2") if f.endswith((".db3", ".mcap")))
    raw2 = (tmp / "ok2" / db3).read_bytes()
    for k, c in enumerate(np.linspace(0, len(raw2) - 1, 6).astype(int)):
        d = tmp / f"trunc2_{k}"
        shutil.copytree(tmp / "ok2", d)
        (d / db3).write_bytes(raw2[:c])
        cases.append((f"ROS 2 storage truncated at {c}", str(d)))
    for k in range(6):
        d = tmp / f"flip2_{k}"
        shutil.copytree(tmp / "ok2", d)
        b = bytearray(raw2)
        for at in rng.integers(len(b), size=1 + k):
            b[at] ^= 1 << int(rng.integers(8))
        (d / db3).write_bytes(bytes(b))
        cases.append((f"ROS 2 storage bytes flipped ({k})", str(d)))
    d = tmp / "meta_garbage"
    shutil.copytree(tmp / "ok2", d)
    (d / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n\x00")
    cases.append(("ROS 2 metadata not YAML", str(d)))
    d = tmp / "meta_empty"
    shutil.copytree(tmp / "ok2", d)
    (d / "metadata.yaml").write_text("")
    cases.append(("ROS 2 metadata empty", str(d)))
    d = tmp / "no_storage"
    shutil.copytree(tmp / "ok2", d)
    (d / db3).unlink()
    cases.append(("ROS 2 storage file missing", str(d)))
    cases += [
        ("String on /joint_states", _bag(tmp / "str.bag", msgtype="String")),
        ("String on /joint_states, ROS 2", _bag(tmp / "str2", ros2=True, msgtype="String")),
        ("empty topic", _bag(tmp / "empty.bag", messages=False)),
        ("empty topic, ROS 2", _bag(tmp / "empty2", ros2=True, messages=False)),
        ("NaN position", _bag(tmp / "nan.bag", q=lambda i: [np.nan if i == 40 else 0.1, 0.2])),
        ("inf position", _bag(tmp / "inf.bag", q=lambda i: [0.1, np.inf if i == 7 else 0.2])),
        ("names reordered in one message",
         _bag(tmp / "reord.bag", names=lambda i: ["j2", "j1"] if i == 30 else ["j1", "j2"])),
        ("a joint missing from one message",
         _bag(tmp / "miss.bag", names=lambda i: ["j1"] if i == 30 else ["j1", "j2"],
              q=lambda i: [0.1] if i == 30 else [0.1, 0.2])),
        ("a third joint in one message",
         _bag(tmp / "more.bag", names=lambda i: ["j1", "j2", "j3"] if i == 30 else ["j1", "j2"],
              q=lambda i: [0.1, 0.2, 0.3] if i == 30 else [0.1, 0.2])),
        ("positions shorter than names",
         _bag(tmp / "short.bag", q=lambda i: [0.1] if i == 30 else [0.1, 0.2])),
        ("a joint name repeated", _bag(tmp / "dup.bag", names=lambda i: ["j1", "j1"])),
        ("stamps going back", _bag(tmp / "back.bag",
                                   stamps=lambda i: (i if i != 50 else 10) * 10**7)),
        ("stamps all equal", _bag(tmp / "same.bag", stamps=lambda i: 0)),
    ]
    (tmp / "nometa").mkdir()
    (tmp / "nometa" / "x.db3").write_bytes(b"")
    cases.append(("folder without metadata.yaml", str(tmp / "nometa")))
    for ext in (".bag", ".db3", ".mcap"):
        (tmp / f"zero{ext}").write_bytes(b"")
        cases.append((f"zero-length {ext}", str(tmp / f"zero{ext}")))
    (tmp / "text.bag").write_text("not a bag at all\n" * 50)
    cases.append(("text named .bag", str(tmp / "text.bag")))
    (tmp / "fake.mcap").write_bytes(b"\x89MCAP0\r\n" + os.urandom(500))
    cases.append(("MCAP magic then noise", str(tmp / "fake.mcap")))
    return cases


def test_hostile_bags_give_one_line_or_a_data_set(tmp_path, capsys):
    pytest.importorskip("rosbags")
    src = tmp_path / "in"
    src.mkdir()
    cases = _bag_cases(src)
    errors = valid = 0
    valid_labels: list[str] = []
    for label, p in cases:
        out = tmp_path / "out" / "d.npz"
        out.parent.mkdir(exist_ok=True)
        t0 = time.perf_counter()
        rc = main(["import", p, "--out", str(out)])
        assert time.perf_counter() - t0 < _SLOW_CASE, label
        err = capsys.readouterr().err
        if rc == 2:
            lines = err.strip().splitlines()
            assert len(lines) == 1, (label, err)
            assert os.path.basename(p) in lines[0], (label, err)  # names the file
            assert "Traceback" not in err, (label, err)
            assert not out.exists(), label
            errors += 1
        else:
            assert rc == 0, (label, rc, err)
            assert out.exists(), label
            from rlwpr.data import load_dataset
            ds = load_dataset(out)
            assert all(np.isfinite(v).all() for v in ds.data.values()
                       if getattr(v, "dtype", None) is not None and v.dtype.kind == "f"), label
            valid += 1
            valid_labels.append(label)
        assert os.listdir(out.parent) in ([], ["d.npz"]), (label, os.listdir(out.parent))
        shutil.rmtree(out.parent)
    with capsys.disabled():
        _report("ROS bags (hostile)", len(cases), errors, valid)
        print("valid:", "; ".join(valid_labels))
    assert valid >= 3  # the two valid bags and the reordered names at least
    assert errors + valid == len(cases)


def test_hostile_bag_errors_are_value_errors_naming_the_file(tmp_path):
    """The library route (:func:`rlwpr.data.import_log`) gives a ValueError too, saying what."""
    pytest.importorskip("rosbags")
    from rlwpr.data import import_log

    cases = dict(_bag_cases(tmp_path))
    want = {"String on /joint_states": "no sensor_msgs/JointState topic",
            "empty topic": "has no messages",
            "NaN position": "NaN or inf",
            "a joint missing from one message": "joint(s) j2 not in the message",
            "positions shorter than names": "no position for every joint",
            "a joint name repeated": "repeated joint name(s) j1",
            "zero-length .bag": "cannot read the bag",
            "folder without metadata.yaml": "no metadata.yaml",
            "stamps going back": "time is not sorted"}
    for label, match in want.items():
        with pytest.raises(ValueError) as exc:
            import_log(cases[label])
        assert match in str(exc.value), (label, str(exc.value))
    from rlwpr.data.logs import read_log

    # a message listing the joints in another order is read by name
    log = read_log(cases["names reordered in one message"])
    assert log.q.shape == (120, 2) and log.joint_names == ["j1", "j2"]


# ------------------------------------------------------------------------ URDFs
def _planar2() -> str:
    import rlwpr

    return (Path(rlwpr.__file__).parent / "robots" / "data" / "planar2.urdf").read_text()


_LAUGHS = ("<?xml version='1.0'?><!DOCTYPE r [<!ENTITY a 'aaaaaaaaaa'>"
           + "".join(f"<!ENTITY {c} '{('&' + p + ';') * 10}'>"
                     for p, c in zip("abcdefgh", "bcdefghi", strict=True))
           + "]><robot name='&i;'><link name='&i;'/></robot>")
_XXE = ("<?xml version='1.0'?><!DOCTYPE r [<!ENTITY x SYSTEM 'file:///etc/passwd'>]>"
        "<robot name='&x;'><link name='base'/></robot>")


def _urdf_texts():
    ok = _planar2()
    no_mass = ok.replace('<mass value="1.5"/>', '<mass value="0"/>').replace(
        'ixx="0.005" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.03"',
        'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"')
    return [
        ("not XML", "this is not xml <<<"),
        ("empty", ""),
        ("XML, not a robot", "<?xml version='1.0'?><html><body/></html>"),
        ("billion laughs", _LAUGHS),
        ("external entity", _XXE),
        ("external DTD", "<?xml version='1.0'?><!DOCTYPE robot SYSTEM 'http://127.0.0.1:9/x.dtd'>"
                         "<robot name='r'><link name='base'/></robot>"),
        ("no joints", "<robot name='r'><link name='base'/></robot>"),
        ("no links", "<robot name='r'/>"),
        ("duplicate joint name", ok.replace('name="elbow"', 'name="shoulder"')),
        ("duplicate link name", ok.replace('<link name="tool"/>', '<link name="link1"/>')),
        ("0-mass link", no_mass),
        ("0-mass link with an inertia (as the PUMA 560's link 1)",
         ok.replace('<mass value="1.5"/>', '<mass value="0"/>')),
        ("inertia not positive semi-definite", ok.replace('izz="0.03"', 'izz="-0.03"')),
        ("negative mass", ok.replace('<mass value="1.5"/>', '<mass value="-1.5"/>')),
        ("NaN mass", ok.replace('<mass value="1.5"/>', '<mass value="nan"/>')),
        ("inf inertia", ok.replace('izz="0.03"', 'izz="inf"')),
        ("mass not a number", ok.replace('<mass value="1.5"/>', '<mass value="heavy"/>')),
        ("NaN origin", ok.replace('<origin xyz="0.5 0 0"', '<origin xyz="nan 0 0"')),
        ("joint to a missing link", ok.replace('<child link="link2"/>', '<child link="nope"/>')),
        ("a kinematic loop", ok.replace('<parent link="link1"/><child link="link2"/>',
                                        '<parent link="link2"/><child link="link1"/>')),
        ("continuous joint", ok.replace('type="revolute"', 'type="continuous"', 1)),
        ("floating joint", ok.replace('type="revolute"', 'type="floating"', 1)),
        ("unknown joint type", ok.replace('type="revolute"', 'type="magic"', 1)),
        ("limits reversed", ok.replace('lower="-2.0" upper="2.5"', 'lower="2.5" upper="-2.0"')),
        ("NUL in text", ok.replace("planar2", "plan\x00ar2")),
        ("truncated", ok[: len(ok) // 2]),
        ("valid", ok),
    ]


_SELECTIONS = [
    ("unknown joint", {"joints": ["shoulder", "wrist"]}),
    ("joint twice", {"joints": ["shoulder", "shoulder"]}),
    ("joints out of order", {"joints": ["elbow", "shoulder"]}),
    ("joints one string", {"joints": "shoulder"}),
    ("joints empty", {"joints": []}),
    ("joints not strings", {"joints": [1, 2]}),
    ("lock NaN", {"lock": {"elbow": float("nan")}}),
    ("lock inf", {"lock": {"elbow": float("inf")}}),
    ("lock not a number", {"lock": {"elbow": "straight"}}),
    ("lock a vector", {"lock": {"elbow": [0.1, 0.2]}}),
    ("lock None value", {"lock": {"elbow": None}}),
    ("lock values as a list (wrong length)", {"lock": [0.1, 0.2, 0.3]}),
    ("lock unknown joint", {"lock": {"wrist": 0.0}}),
    ("lock one string", {"lock": "elbow"}),
    ("lock everything", {"lock": ["shoulder", "elbow"]}),
    ("kept and locked", {"joints": ["shoulder", "elbow"], "lock": ["elbow"]}),
    ("lock a fixed joint", {"lock": ["tool_joint"]}),
    ("lock outside the limits", {"lock": {"elbow": 1e6}}),
    ("valid: keep the shoulder", {"joints": ["shoulder"]}),
    ("valid: lock the elbow at 0.3", {"lock": {"elbow": 0.3}}),
]


def _check_robot(r):
    q = np.zeros(r.n)
    tau = r.rnea(q, q, q) if hasattr(r, "rnea") else r.inverse_dynamics(q, q, q)
    assert np.isfinite(tau).all()


def test_hostile_urdfs_and_joint_selections_raise_value_error(tmp_path):
    pytest.importorskip("pinocchio")
    from rlwpr.robots import from_urdf

    cases = [(label, text, {}) for label, text in _urdf_texts()]
    cases += [(label, _planar2(), kw) for label, kw in _SELECTIONS]
    errors = valid = 0
    valid_labels: list[str] = []
    for k, (label, text, kw) in enumerate(cases):
        p = tmp_path / f"u{k}.urdf"
        p.write_text(text, encoding="utf-8")
        t0 = time.perf_counter()
        try:
            r = from_urdf(p, **kw)
        except ValueError as exc:
            assert str(exc).strip() and "\n" not in str(exc).strip()[:1], label
            errors += 1
        else:
            _check_robot(r)
            valid += 1
            valid_labels.append(label)
        assert time.perf_counter() - t0 < _SLOW_CASE, label
    # files that are not UTF-8 text, a folder, and a missing file
    (tmp_path / "bin.urdf").write_bytes(b"\xff\xfe\x00<robot" + bytes(range(256)))
    (tmp_path / "dir.urdf").mkdir()
    extra = [tmp_path / "bin.urdf", tmp_path / "dir.urdf", tmp_path / "absent.urdf"]
    for p in extra:
        with pytest.raises(ValueError):
            from_urdf(p)
        errors += 1
    n = len(cases) + len(extra)
    _report("URDFs and joint selections (hostile)", n, errors, valid)
    print("valid:", "; ".join(valid_labels))
    assert valid_labels == ["0-mass link with an inertia (as the PUMA 560's link 1)", "valid",
                            "lock None value", "valid: keep the shoulder",
                            "valid: lock the elbow at 0.3"], valid_labels
    assert errors + valid == n


def test_huge_urdf_refused_within_bounded_memory(tmp_path):
    """A 20 MB URDF (a long comment) is refused by its size before parsing, in a child whose
    address space is capped at 1.5 GB."""
    pytest.importorskip("pinocchio")
    import subprocess
    import sys

    p = tmp_path / "huge.urdf"
    ok = _planar2()
    with open(p, "w") as f:
        f.write(ok.replace("<robot", "<!-- " + "x" * (20 << 20) + " --><robot", 1))
    code = ("import resource, sys\n"
            "resource.setrlimit(resource.RLIMIT_AS, (3 << 29, 3 << 29))\n"
            "from rlwpr.robots import from_urdf\n"
            "try:\n    from_urdf(sys.argv[1])\n"
            "except ValueError as e:\n    print('VALUEERROR', e); sys.exit(0)\n"
            "sys.exit(3)\n")
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "OPENBLAS_NUM_THREADS": "1"}
    r = subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True, text=True,
                       timeout=120, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "VALUEERROR" in r.stdout and "longer than" in r.stdout, r.stdout


def test_semiparametric_file_with_hostile_urdf_text_raises_value_error(tmp_path):
    """The URDF text a SemiparametricDynamics file carries goes through the same parser:
    every hostile text above, put in a saved model's file, loads as a ValueError."""
    pytest.importorskip("pinocchio")
    import rlwpr
    from rlwpr import load
    from rlwpr.robots import from_urdf
    from rlwpr.semiparametric import SemiparametricDynamics

    m = SemiparametricDynamics(from_urdf(Path(rlwpr.__file__).parent / "robots" / "data" /
                                         "planar2.urdf"), residual=None)
    m.save(tmp_path / "s.npz")
    z = dict(np.load(tmp_path / "s.npz"))
    assert "urdf" in z
    texts = [(label, t) for label, t in _urdf_texts() if label != "valid"]
    errors = valid = 0
    for label, text in texts:
        zz = dict(z, urdf=np.array(text))
        np.savez(tmp_path / "h.npz", **zz)
        t0 = time.perf_counter()
        try:
            m2 = load(tmp_path / "h.npz")
        except ValueError:
            errors += 1
        else:  # a text the parser accepts must give a working model
            q = np.zeros((1, 3 * m2.robot.n)) if hasattr(m2, "robot") else None
            assert q is None or np.isfinite(m2.predict(q)).all(), label
            valid += 1
        assert time.perf_counter() - t0 < _SLOW_CASE, label
    _report("semiparametric files with hostile URDF text", len(texts), errors, valid)
    assert errors + valid == len(texts)
