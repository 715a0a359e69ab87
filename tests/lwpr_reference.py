"""A slow, plain reference of one LWPR sub-model, written from lwpr.md §1-§6.

For tests only. It is organised differently from the compiled kernels on
purpose: one Python object per receptive field (RF), numpy matrix expressions
(dq/dM = 2·(M dx) dxᵀ, dJ2/dM = 4γ·M D, ...) masked to the upper triangle or
the diagonal, no flat arrays, no shared workspace. It follows the reference C
library's behaviour where lwpr.md states it (no clamp on 1 − h, e_cv and E of
the mature projections, lambda[0] in the enough-data test, the template's
number of projections, sum_w discounted before §5/§6, the prune tie-break), so
that it exercises the paths the C traces in tests/data/lwpr-c do not: full
distance metric, meta-learning, the bisquare kernel, n = 1.

Everything is in normalised units (norm_in = norm_out = 1).
"""

from __future__ import annotations

import math

import numpy as np

DEFAULTS = {"init_D": 25.0, "init_alpha": 50.0, "penalty": 1e-6, "w_gen": 0.1,
            "w_prune": 1.0, "add_threshold": 0.5, "diag_only": True, "update_D": True,
            "meta": False, "meta_rate": 250.0, "init_lambda": 0.999,
            "final_lambda": 0.99999, "tau_lambda": 0.9999, "init_S2": 1e-10,
            "kernel": "gaussian"}
CUT = 0.001  # update cut-off on w
STATS = {"h_max": 0.0, "metric_steps": 0, "halvings": 0}  # what a stream exercised


class RF:
    """State of one RF (lwpr.md §2); projections are the columns of U, P, SXY, SSX."""

    def __init__(self, n: int, c: np.ndarray, y: float, p: dict, tmpl: RF | None):
        self.n = n
        self.c = c.copy()
        if tmpl is None:
            D = np.eye(n) * p["init_D"] if np.ndim(p["init_D"]) == 0 else np.array(p["init_D"])
            self.D = D.copy()
            self.M = np.linalg.cholesky(D).T
            self.alpha = np.full((n, n), float(p["init_alpha"]))
            self.beta0 = y
            self.R = 2 if n > 1 else 1
        else:
            self.D, self.M, self.alpha = tmpl.D.copy(), tmpl.M.copy(), tmpl.alpha.copy()
            self.beta0 = tmpl.beta0
            self.R = tmpl.R
        self.b = np.log(self.alpha + 1e-10)
        self.hm = np.zeros((n, n))
        self.mean_x = np.zeros(n)
        self.var_x = np.zeros(n)
        self.U = np.eye(n)
        self.P = np.eye(n)
        self.beta = np.zeros(n)
        self.SXY = np.zeros((n, n))
        self.SSX = np.zeros((n, n))
        self.SSs2 = np.full(n, p["init_S2"])
        self.SSY = np.zeros(n)
        self.H = np.zeros(n)
        self.r = np.zeros(n)
        self.sum_w = np.full(n, 1e-10)
        self.n_data = np.full(n, 1e-10)
        self.lam = np.full(n, p["init_lambda"])
        self.e_cv2 = np.zeros(n)
        self.sum_e2 = 0.0
        self.SSp = 0.0
        self.trust = False

    def project(self, z: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """s_i = u_iᵀ z_i, z_{i+1} = z_i − p_i s_i (§4b); returns s and the z_i."""
        zs, s = [z], np.zeros(self.R)
        for i in range(self.R):
            s[i] = self.U[:, i] @ zs[i]
            zs.append(zs[i] - self.P[:, i] * s[i])
        return s, zs

    def mature(self) -> bool:
        return bool(self.n_data[self.R - 1] > 2 * self.n)

    def predict(self, x: np.ndarray) -> float:
        s, _ = self.project(x - self.mean_x)
        ru = self.R if self.mature() else self.R - 1
        return self.beta0 + float(self.beta[:ru] @ s[:ru])


def activation(rf: RF, x: np.ndarray, kernel: str) -> tuple[float, float, float]:
    """w, dw/dq, d²w/dq² (§1)."""
    dx = x - rf.c
    q = float(dx @ rf.D @ dx)
    if kernel == "gaussian":
        w = math.exp(-0.5 * q)
        return w, -0.5 * w, 0.25 * w
    t = 1.0 - 0.25 * q
    if t < 0:
        return 0.0, 0.0, 0.0
    return t * t, -0.5 * t, 0.125


def update_rf(rf: RF, x: np.ndarray, y: float, w: float, dwdq: float, d2wdq2: float,
              p: dict) -> float:
    """§4a-§4h for one RF; returns its prediction with the new parameters."""
    n, R = rf.n, rf.R
    lam = rf.lam[:R].copy()
    # 4a
    wl = rf.sum_w[0] * rf.lam[0]
    rf.mean_x = (wl * rf.mean_x + w * x) / (wl + w)
    z = x - rf.mean_x
    rf.var_x = (wl * rf.var_x + w * z ** 2) / (wl + w)
    rf.beta0 = (wl * rf.beta0 + w * y) / (wl + w)
    t = y - rf.beta0
    # 4b
    s, zs = rf.project(z)
    e = t - np.cumsum(rf.beta[:R] * s)
    tau = np.concatenate([[t], e[:-1]])
    rf.sum_w[:R] = lam * rf.sum_w[:R] + w  # 4h, before §5/§6 see it
    # 4c
    for i in range(R):
        rf.SXY[:, i] = (0.9 + 0.1 * lam[i]) * rf.SXY[:, i] + w * tau[i] * zs[i]
        nrm = np.linalg.norm(rf.SXY[:, i])
        if nrm * nrm > 1e-24:
            rf.U[:, i] = rf.SXY[:, i] / nrm
    rf.SSs2[:R] = lam * rf.SSs2[:R] + w * s ** 2
    rf.SSY[:R] = lam * rf.SSY[:R] + w * tau * s
    for i in range(R):
        rf.SSX[:, i] = lam[i] * rf.SSX[:, i] + w * s[i] * zs[i]
        rf.P[:, i] = rf.SSX[:, i] / rf.SSs2[i]
    rf.beta[:R] = rf.SSY[:R] / rf.SSs2[:R]
    rf.SSp = lam[R - 1] * rf.SSp + w * w * float(np.sum(s ** 2 / rf.SSs2[:R]))
    # 4d
    sn, _ = rf.project(z)
    mature = rf.mature()
    ru = R if mature else R - 1
    fit = float(rf.beta[:ru] @ sn[:ru])
    e_fit = t - fit
    e_cv = float(e[max(ru, 1) - 1])
    if rf.n_data[0] * (1 - rf.lam[0]) > 0.1:
        rf.sum_e2 = lam[R - 1] * rf.sum_e2 + w * e_fit ** 2
        rf.e_cv2[:R] = lam * rf.e_cv2[:R] + w * e ** 2
    if rf.n_data[0] > 2 * n:
        rf.trust = True
    yk = rf.beta0 + fit
    # 4f / §6
    ok = rf.n_data[:R] * (1 - rf.lam[0]) > 0.1
    if p["update_D"] and ok[0]:
        _metric_step(rf, x, w, dwdq, d2wdq2, sn, ok, e_cv, e_fit, mature, p)
    # 4g / §5
    if 2 <= R < n:
        mse = rf.e_cv2[:R] / rf.sum_w[:R] + 1e-10
        if (mse[R - 1] < p["add_threshold"] * mse[R - 2]
                and rf.n_data[R - 1] > 0.99 * rf.n_data[0]
                and rf.n_data[R - 1] * (1 - rf.lam[R - 1]) > 0.5):
            i = R
            rf.U[:, i] = rf.P[:, i] = np.eye(n)[i]
            rf.SXY[:, i] = rf.SSX[:, i] = 0.0
            rf.beta[i] = rf.SSY[i] = rf.H[i] = rf.r[i] = rf.e_cv2[i] = rf.n_data[i] = 0.0
            rf.SSs2[i] = p["init_S2"]
            rf.sum_w[i] = 1e-10
            rf.lam[i] = p["init_lambda"]
            rf.SSp = 0.0
            rf.R = R + 1
    # 4h
    R = rf.R
    rf.n_data[:R] = rf.lam[:R] * rf.n_data[:R] + 1
    rf.lam[:R] = p["tau_lambda"] * rf.lam[:R] + p["final_lambda"] * (1 - p["tau_lambda"])
    return yk


def _metric_step(rf, x, w, dwdq, d2wdq2, s, ok, e_cv, e_fit, mature, p) -> None:
    """§6 in matrix form, including meta-learning."""
    n, R = rf.n, rf.R
    gam = p["penalty"] / n
    SS = rf.SSs2[:R]
    h = w * float(np.sum(np.where(ok, s ** 2 / SS, 0.0)))
    STATS["h_max"] = max(STATS["h_max"], h)
    STATS["metric_steps"] += 1
    W = rf.sum_w[0]
    E = rf.e_cv2[R - 1] if (R == 1 or mature) else rf.e_cv2[R - 2]
    T = min(1.0, (rf.sum_e2 / (E + 1e-10)) ** 4)
    Ps = np.where(ok, s / SS, 0.0)
    Pse = Ps * e_fit
    H, r = rf.H[:R], rf.r[:R]
    dJ1 = -E / W ** 2 + (e_cv ** 2 - 2 * np.sum(Pse * H) - 2 * np.sum(Ps ** 2 * r)) / W
    dx = x - rf.c
    mask = np.eye(n, dtype=bool) if p["diag_only"] else np.triu(np.ones((n, n), dtype=bool))
    dqdM = 2.0 * np.outer(rf.M @ dx, dx)
    dwdM = dwdq * dqdM
    dJ2dM = 4.0 * gam * rf.M @ rf.D
    dJdM = np.where(mask, dwdM * dJ1 + (w / W) * dJ2dM, 0.0)
    if p["meta"]:
        d2wdM2 = d2wdq2 * dqdM ** 2 + 2.0 * dwdq * np.outer(np.ones(n), dx ** 2)
        Mu = np.triu(rf.M)
        d2J2 = 2 * gam * (2 * np.diag(rf.D)[None, :] + 2 * np.sum(Mu ** 2, axis=1)[:, None]
                          + 2 * Mu ** 2)
        sPse = float(s @ Pse)
        d2J1 = (-e_cv ** 2 / W ** 2 - (2 / W) * np.sum((-Pse / W - 2 * Ps * sPse) * H)
                + (2 / W) * e_fit ** 2 * h / w - (e_cv ** 2 - 2 * np.sum(Pse * H)) / W ** 2
                + E / W ** 3)
        d2JdM2 = d2wdM2 * dJ1 + dwdM ** 2 * d2J1 + (w / W) * d2J2
        b = rf.b - np.clip(p["meta_rate"] * T * dJdM * rf.hm, -0.1, 0.1)
        rf.b = np.where(mask, np.clip(b, -10, 10), rf.b)
        rf.alpha = np.where(mask, np.exp(rf.b), rf.alpha)
        hm = rf.hm * np.maximum(0.0, 1 - rf.alpha * d2JdM2 * T) - rf.alpha * dJdM * T
        rf.hm = np.where(mask, hm, rf.hm)
    dM = np.where(mask, rf.alpha * dJdM * T, 0.0)
    big = mask & (dM > 0.1 * np.max(np.abs(rf.M[mask])))
    STATS["halvings"] += int(big.sum())
    rf.alpha = np.where(big, 0.5 * rf.alpha, rf.alpha)
    rf.M = rf.M - np.where(big, 0.0, dM)
    rf.D = rf.M.T @ rf.M
    c1 = np.where(ok, (w / (1 - h)) * s * e_cv * T, 0.0)  # no clamp on 1 − h
    c2 = np.where(ok, (w * w * e_cv ** 2 / (1 - h)) * s ** 2 * T, 0.0)
    rf.H[:R] = np.where(ok, rf.lam[:R] * H + c1, H)
    rf.r[:R] = np.where(ok, rf.lam[:R] * r + c2, r)


class SubModel:
    """One output's RFs; update/predict as lwpr.md §4 (after the loop) and §1."""

    def __init__(self, n: int, **params):
        self.n = n
        self.p = {**DEFAULTS, **params}
        self.rfs: list[RF] = []
        self.n_pruned = 0

    def update(self, x: np.ndarray, y: float) -> float:
        wmax = wsec = 0.0
        imax = isec = -1
        sw = swy = 0.0
        for k, rf in enumerate(self.rfs):
            w, dwdq, d2wdq2 = activation(rf, x, self.p["kernel"])
            if w > wsec:
                if w > wmax:
                    wsec, isec, wmax, imax = wmax, imax, w, k
                else:
                    wsec, isec = w, k
            if w > CUT:
                yk = update_rf(rf, x, y, w, dwdq, d2wdq2, self.p)
                if rf.trust:
                    sw += w
                    swy += w * yk
        if wmax <= self.p["w_gen"]:
            tmpl = None
            if imax >= 0 and wmax > 0.1 * self.p["w_gen"] and self.rfs[imax].trust:
                tmpl = self.rfs[imax]
            self.rfs.append(RF(self.n, x, y, self.p, tmpl))
        elif wsec > self.p["w_prune"]:
            ta, tb = np.trace(self.rfs[imax].D), np.trace(self.rfs[isec].D)
            victim = imax if ta < tb else isec
            last = self.rfs.pop()
            if victim < len(self.rfs):
                self.rfs[victim] = last
            self.n_pruned += 1
        return swy / sw if sw > 0 else 0.0

    def predict(self, x: np.ndarray, cutoff: float = 0.001) -> float:
        sw = swy = 0.0
        for rf in self.rfs:
            w = activation(rf, x, self.p["kernel"])[0]
            if w > cutoff and rf.trust:
                sw += w
                swy += w * rf.predict(x)
        return swy / sw if sw > 0 else 0.0
