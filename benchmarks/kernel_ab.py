"""A/B speed of the compiled kernels: this source tree against a git ref, in one process.

    python benchmarks/kernel_ab.py --base main            # 11 alternating rounds
    python benchmarks/kernel_ab.py --base 003a8d0 --compile

Both versions of the package are imported side by side (copied to a scratch
directory as ``rlwpr_base`` and ``rlwpr_head``; the package imports itself
relatively), the same models are trained in each, and the compiled kernels are
timed alternately, so that the machine's state is the same for both: on a
shared machine, absolute times from separate runs differ by more than the
effect being measured. Timed: ``predict_batch`` per row (without and with the
confidence bound) and 500 ``update`` calls on a copy of the trained state.
Every prediction is also compared bit for bit. ``--compile`` adds the cold
compile time of each version (fresh interpreter, empty numba cache).

Problems: the 2-D cross of ``learner_speed.py`` (5,000 updates; LWPR, RFWR,
RLWPR) and 12 inputs on a 3-D manifold with 6 outputs (20,000 updates; LWPR,
RLWPR). ``--puma DIR`` adds the networks a full ``rlwpr reproduce --out DIR``
saved (``rlwpr.npz``: RLWPR on (q_d, q̇_d); ``lwpr.npz``: LWPR on 18 inputs),
timed on 2,000 test rows of ``DIR/dataset.npz``. The results of this benchmark
are in docs/architecture.md.
"""

from __future__ import annotations

import argparse
import importlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASES = ("lwpr2", "rfwr2", "rlwpr2", "lwpr12", "rlwpr12")


def _copy_package(dest: Path, name: str, ref: str | None) -> None:
    """src/rlwpr of the work tree (ref None) or of a git ref, as package `name` in dest."""
    if ref is None:
        shutil.copytree(ROOT / "src" / "rlwpr", dest / name,
                        ignore=shutil.ignore_patterns("__pycache__"))
        return
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "src/rlwpr"],
                         capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=tar, check=True)
    (dest / "src" / "rlwpr").rename(dest / name)


def _problems():
    rng = np.random.default_rng(0)
    X2 = rng.uniform(-1, 1, (5000, 2))
    f = np.maximum.reduce([np.exp(-10 * X2[:, 0] ** 2), np.exp(-50 * X2[:, 1] ** 2),
                           1.25 * np.exp(-5 * (X2 ** 2).sum(1))])
    Y2 = (f + rng.uniform(-0.05, 0.05, 5000))[:, None]
    g = np.linspace(-1, 1, 41)
    P2 = np.array([[a, c] for a in g for c in g])
    r = np.random.default_rng(1234)
    A, b, C = r.normal(0, 1, (12, 3)), r.uniform(0, np.pi, 12), r.normal(0, 1, (6, 3))
    Z = np.random.default_rng(0).uniform(-1, 1, (20000, 3))
    X12 = np.sin(Z @ A.T + b)
    Y12 = np.sin(Z @ C.T)
    k2 = dict(init_D=50.0, init_alpha=250.0, w_gen=0.2)
    k12 = dict(init_D=0.3, w_gen=0.1, init_alpha=5.0)
    return {"lwpr2": ("LWPR", X2, Y2, P2, k2), "rfwr2": ("RFWR", X2, Y2, P2, k2),
            "rlwpr2": ("RLWPR", X2, Y2, P2, k2), "lwpr12": ("LWPR", X12, Y12, X12[:2000], k12),
            "rlwpr12": ("RLWPR", X12, Y12, X12[:2000], k12)}


def _time_predict(K, m, P, want_conf):
    out = np.zeros((len(P), m.n_out))
    conf = np.zeros_like(out)
    t = time.perf_counter()
    K.predict_batch(m._F, m._G, m._S, m._prm, m._lay, m._ws, P, 0.001, False, want_conf,
                    out, conf)
    return (time.perf_counter() - t) / len(P) * 1e6, out


def _time_update(K, m, X, Y):
    F, G, S, prm, ws = m._F.copy(), m._G.copy(), m._S.copy(), m._prm.copy(), m._ws.copy()
    out = np.zeros(m.n_out)
    t = time.perf_counter()
    for i in range(500):
        K.update(F, G, S, prm, m._lay, ws, X[i], Y[i], out)
    return (time.perf_counter() - t) / 500 * 1e6


_COMPILE = """
import time, numpy as np
t = time.perf_counter()
from {pkg} import LWPR, RFWR, RLWPR
for c in (LWPR, RFWR, RLWPR):
    m = c(2, 1)
    m.update(np.zeros(2), np.zeros(1))
    if c is RLWPR:
        m.predict_one(np.zeros(2))
    else:
        m.predict(np.zeros(2))
        m.predict(np.zeros((3, 2)))
print(time.perf_counter() - t)
"""


def compile_time(parent: Path, pkg: str) -> float:
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(parent)}
        r = subprocess.run([sys.executable, "-c", _COMPILE.format(pkg=pkg)], env=env,
                           capture_output=True, text=True, check=True)
    return float(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="main", help="git ref to compare against (default main)")
    ap.add_argument("--rounds", type=int, default=11)
    ap.add_argument("--compile", action="store_true", help="also the cold compile times")
    ap.add_argument("--puma", metavar="DIR", help="also the E1 networks saved in DIR")
    args = ap.parse_args()
    if args.rounds < 1:
        ap.error("--rounds must be at least 1")
    cases = list(CASES)
    if args.puma:
        need = [Path(args.puma) / f for f in ("dataset.npz", "rlwpr.npz", "lwpr.npz")]
        if missing := [str(f) for f in need if not f.is_file()]:
            ap.error(f"--puma: missing {', '.join(missing)}")
        cases += ["rlwpr_puma", "lwpr18_puma"]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        try:
            _copy_package(tmp, "rlwpr_base", args.base)
        except subprocess.CalledProcessError:
            ap.error(f"--base {args.base!r} is not a git ref with src/rlwpr in {ROOT}")
        _copy_package(tmp, "rlwpr_head", None)
        if args.compile:
            for pkg in ("rlwpr_base", "rlwpr_head"):
                print(f"cold compile {pkg}: {compile_time(tmp, pkg):.1f} s", flush=True)
        sys.path.insert(0, str(tmp))
        tags = ("rlwpr_base", "rlwpr_head")
        pk = {t: importlib.import_module(t) for t in tags}
        kern = {t: importlib.import_module(t + "._kernels") for t in tags}
        probs = _problems()
        models = {}
        for t in tags:
            for case in CASES:
                cls, X, Y, _, kw = probs[case]
                m = getattr(pk[t], cls)(X.shape[1], Y.shape[1], **kw)
                for x, y in zip(X, Y, strict=True):
                    m.update(x, y)
                models[t, case] = m
        if args.puma:
            d = np.load(Path(args.puma) / "dataset.npz")
            test = d["is_test"].astype(bool)
            X18 = np.hstack([d["q_d"], d["qd_d"], d["qdd_d"]])[test][:2000]
            Y = np.ascontiguousarray(d["tau"][test][:2000])
            for case, f, X in (("rlwpr_puma", "rlwpr.npz", X18[:, :12]),
                               ("lwpr18_puma", "lwpr.npz", X18)):
                X = np.ascontiguousarray(X)
                probs[case] = ("", X, Y, X, {})
                for t in tags:
                    models[t, case] = pk[t].load(Path(args.puma) / f)
        acc: dict = {}
        same = {case: True for case in cases}
        for rd in range(args.rounds):
            order = tags if rd % 2 else tags[::-1]
            for case in cases:
                _, X, Y, P, _ = probs[case]
                outs = {}
                for what in ("predict", "predict+conf", "update"):
                    for t in order:
                        m = models[t, case]
                        if what == "update":
                            v = _time_update(kern[t], m, X, Y)
                        else:
                            v, outs[t] = _time_predict(kern[t], m, P, what != "predict")
                        acc.setdefault((case, what, t), []).append(v)
                same[case] &= bool(np.array_equal(outs[tags[0]], outs[tags[1]]))
    print(f"\nµs per call, minimum (median) over {args.rounds} alternating rounds; "
          f"base = {args.base}, head = this tree\n")
    print("| case | call | base | head | head/base | predictions identical |")
    print("|---|---|---|---|---|---|")
    for case in cases:
        for what in ("predict", "predict+conf", "update"):
            a = np.array(acc[case, what, "rlwpr_base"])
            b = np.array(acc[case, what, "rlwpr_head"])
            print(f"| {case} | {what} | {a.min():.2f} ({np.median(a):.2f}) | {b.min():.2f} "
                  f"({np.median(b):.2f}) | {b.min() / a.min():.2f} | {same[case]} |")


if __name__ == "__main__":
    main()
