"""When and why recurrence helps: the ablation table of RLWPR (prints markdown).

    python benchmarks/rlwpr_ablation.py [part1|part2]

Every RLWPR row is free-running (the model's own past output fed back), and
also series-parallel (the true past output fed in, ``predict_sequence(X,
history=Y)``), the one-step-ahead view of the same network.

Part 1, a dynamic system whose output depends on its own past:
y(n) = f(x(n)) + 0.8·y(n−1) (``rlwpr.problems.dynamic``), 60 training and 20
test trajectories of 300 steps, 5 epochs, init_D = 40 for every model.
LWPR sees x(n) only; the "oracle" LWPR sees [x(n), y(n−1)] with the *true* past
(one-step prediction); RLWPR sees x(n) only and runs free on the test set;
``presentation=samples`` rows train it in sample order (shuffled samples, each
after a free-running burn-in of 10 steps, ``RLWPR.fit(presentation="samples")``).

Part 2, the paper's structural claim on a mechanical system: a planar 2-link
arm (no gravity, point masses at the link ends, viscous joint friction) along
smooth random trajectories; the gravity-free inverse dynamics learned from
(q, q̇) by RLWPR versus from (q, q̇, q̈) by LWPR — nMSE and RF counts, no
pass/fail threshold. The input-history rows give RLWPR the one-step differences of
q̇ in its local models (``input_history``, docs/algorithm/rlwpr.md §1b), still
without q̈.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from rlwpr import LWPR, RLWPR
from rlwpr.problems.dynamic import make_sequences, nmse, with_true_past


def part1() -> None:
    train, test = make_sequences(60, seed=1), make_sequences(20, seed=2)
    Xtr = np.concatenate([s[0] for s in train])
    Ytr = np.concatenate([s[1] for s in train])
    Xte = np.concatenate([s[0] for s in test])
    Yte = np.concatenate([s[1] for s in test])
    D = 40.0
    rows = []
    t = time.perf_counter()
    m = LWPR(1, 1, init_D=D).fit(Xtr, Ytr, epochs=5)
    rows.append(("LWPR, x(n) only", nmse(m.predict(Xte), Yte), m.num_rfs[0],
                 time.perf_counter() - t))
    Xo, Yo = with_true_past(train)
    Xot, Yot = with_true_past(test)
    t = time.perf_counter()
    m = LWPR(2, 1, init_D=D).fit(Xo, Yo, epochs=5)
    rows.append(("LWPR oracle, [x(n), true y(n-1)], one-step", nmse(m.predict(Xot), Yot),
                 m.num_rfs[0], time.perf_counter() - t))
    variants = [
        ("RLWPR local (default, w_own_history=0.1), x(n) only", {}),
        ("RLWPR local, w_own_history=0.001 (the literal reading)", dict(w_own_history=0.001)),
        ("RLWPR local, w_own_history=0.3", dict(w_own_history=0.3)),
        ("RLWPR global", dict(recurrence="global")),
        ("RLWPR local, no regularisation", dict(alpha_reg=0.0)),
        ("RLWPR global, no regularisation", dict(recurrence="global", alpha_reg=0.0)),
        ("RLWPR local, order 2", dict(order=2)),
        ("RLWPR local, teacher forcing", dict(teacher_forcing=True)),
        ("RLWPR global, teacher forcing", dict(recurrence="global", teacher_forcing=True)),
        ("RLWPR local, lambda_rec=0.99", dict(lambda_rec=0.99)),
    ]
    variants += [("RLWPR global, init_D=100", dict(recurrence="global", init_D=100.0)),
                 ("RLWPR local, init_D=100", dict(init_D=100.0)),
                 # sample order (shuffled samples, free-running burn-in of 10 steps), as E1
                 ("RLWPR local, presentation=samples", dict(_fit=dict(presentation="samples"))),
                 ("RLWPR global, presentation=samples",
                  dict(recurrence="global", _fit=dict(presentation="samples"))),
                 ("RLWPR local, presentation=samples, init_D=100",
                  dict(init_D=100.0, _fit=dict(presentation="samples")))]
    rows = [(*r[:2], float("nan"), *r[2:]) for r in rows]
    t = time.perf_counter()
    m = LWPR(2, 1, init_D=100.0).fit(Xo, Yo, epochs=5)
    rows.append(("LWPR oracle, init_D=100", nmse(m.predict(Xot), Yot), float("nan"),
                 m.num_rfs[0], time.perf_counter() - t))
    for name, kw in variants:
        kw = dict(kw)
        fit_kw = kw.pop("_fit", {})
        t = time.perf_counter()
        r = RLWPR(1, 1, **{"init_D": D, **kw}).fit(train, epochs=5, **fit_kw)
        secs = time.perf_counter() - t
        P = np.concatenate([r.predict_sequence(s[0]) for s in test])
        S = np.concatenate([series_parallel(r, s[0], s[1]) for s in test])
        rows.append((name, nmse(P, Yte), nmse(S, Yte), r.num_rfs[0], secs))
    print("\n### y(n) = f(x(n)) + 0.8 y(n-1): test nMSE\n")
    print("| model | free-running | series-parallel (true y(n−1) fed in) | RFs | train s |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]:.2e} | {r[2]:.2e} | {r[3]} | {r[4]:.1f} |")


def series_parallel(r, X, Y):
    """One-step predictions with the true past output fed in (``history=``; emulated
    by a reset to the true past for a library version without it)."""
    try:
        return r.predict_sequence(X, history=Y)
    except TypeError:
        out = []
        for i in range(len(X)):
            r.reset(Y[i - 1] if i else np.zeros(Y.shape[1]))
            out.append(r.predict_one(X[i]).copy())
        return np.array(out)


def arm_torque(q, qd, qdd, m=(1.0, 0.8), l=(0.5, 0.4), b=(0.3, 0.2)):
    """Inverse dynamics of a planar 2-link arm with point masses at the link ends."""
    m1, m2 = m
    l1, l2 = l
    c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
    M11 = (m1 + m2) * l1 ** 2 + m2 * l2 ** 2 + 2 * m2 * l1 * l2 * c2
    M12 = m2 * l2 ** 2 + m2 * l1 * l2 * c2
    M22 = np.full_like(c2, m2 * l2 ** 2)
    h = m2 * l1 * l2 * s2
    t1 = M11 * qdd[:, 0] + M12 * qdd[:, 1] - h * (2 * qd[:, 0] * qd[:, 1] + qd[:, 1] ** 2)
    t2 = M12 * qdd[:, 0] + M22 * qdd[:, 1] + h * qd[:, 0] ** 2
    return np.column_stack([t1 + b[0] * qd[:, 0], t2 + b[1] * qd[:, 1]])


def arm_sequences(n_seq, length=400, dt=0.01, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(length) * dt
    seqs = []
    for _ in range(n_seq):
        f = rng.uniform(0.1, 0.6, (2, 3))
        a = rng.uniform(0.2, 0.6, (2, 3))
        ph = rng.uniform(0, 2 * np.pi, (2, 3))
        w = 2 * np.pi * f
        arg = w[:, :, None] * t[None, None, :] + ph[:, :, None]
        q = (a[:, :, None] * np.sin(arg)).sum(1).T
        qd = (a[:, :, None] * w[:, :, None] * np.cos(arg)).sum(1).T
        qdd = (-a[:, :, None] * w[:, :, None] ** 2 * np.sin(arg)).sum(1).T
        seqs.append((q, qd, qdd, arm_torque(q, qd, qdd)))
    return seqs


def part2() -> None:
    train, test = arm_sequences(80, seed=3), arm_sequences(20, seed=4)
    Yte = np.concatenate([s[3] for s in test])
    rows = []
    X18 = np.concatenate([np.hstack(s[:3]) for s in train])
    Y = np.concatenate([s[3] for s in train])
    for D in (0.5, 2.0):
        t = time.perf_counter()
        m = LWPR(6, 2, init_D=D, w_gen=0.2).fit(X18, Y, epochs=5)
        P = m.predict(np.concatenate([np.hstack(s[:3]) for s in test]))
        rows.append((f"LWPR on (q, qd, qdd), init_D={D}", nmse(P, Yte), m.num_rfs,
                     time.perf_counter() - t))
    for D in (0.5, 2.0):
        for rec, pres in (("local", "sequences"), ("global", "sequences"),
                          ("local", "samples")):
            t = time.perf_counter()
            r = RLWPR(4, 2, init_D=D, w_gen=0.2, recurrence=rec, order=2).fit(
                [(np.hstack(s[:2]), s[3]) for s in train], epochs=5, presentation=pres)
            secs = time.perf_counter() - t
            P = np.concatenate([r.predict_sequence(np.hstack(s[:2])) for s in test])
            rows.append((f"RLWPR {rec} order 2 on (q, qd), presentation={pres}, init_D={D}",
                         nmse(P, Yte), r.num_rfs, secs))
            S = np.concatenate([series_parallel(r, np.hstack(s[:2]), s[3]) for s in test])
            rows.append(("  same, series-parallel (true torque fed in)", nmse(S, Yte),
                         r.num_rfs, secs))
        for pres in ("sequences", "samples"):
            t = time.perf_counter()
            r = RLWPR(4, 2, init_D=D, w_gen=0.2, order=2, input_history=[2, 3]).fit(
                [(np.hstack(s[:2]), s[3]) for s in train], epochs=5, presentation=pres)
            secs = time.perf_counter() - t
            P = np.concatenate([r.predict_sequence(np.hstack(s[:2])) for s in test])
            rows.append((f"RLWPR local order 2 on (q, qd), input history on qd, "
                         f"presentation={pres}, init_D={D}", nmse(P, Yte), r.num_rfs, secs))
            S = np.concatenate([series_parallel(r, np.hstack(s[:2]), s[3]) for s in test])
            rows.append(("  same, series-parallel (true torque fed in)", nmse(S, Yte),
                         r.num_rfs, secs))
        t = time.perf_counter()
        m = LWPR(4, 2, init_D=D, w_gen=0.2).fit(
            np.concatenate([np.hstack(s[:2]) for s in train]), Y, epochs=5)
        P = m.predict(np.concatenate([np.hstack(s[:2]) for s in test]))
        rows.append((f"LWPR on (q, qd) only, init_D={D}", nmse(P, Yte), m.num_rfs,
                     time.perf_counter() - t))
    print("\n### 2-link arm inverse dynamics along smooth trajectories (test nMSE)\n")
    print("| model | test nMSE | RFs per output | train s |")
    print("|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]:.4f} | {r[2]} | {r[3]:.1f} |")


if __name__ == "__main__":
    which = sys.argv[1:] or ["part1", "part2"]
    if "part1" in which:
        part1()
    if "part2" in which:
        part2()
