"""The kernel registry (rlwpr._kernels.weights) and the named layout (rlwpr._layout)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from rlwpr import LWPR, RLWPR
from rlwpr import _kernels as K
from rlwpr import _layout as L
from rlwpr._kernels import weights as W

IDS = sorted(W.KERNEL_IDS.values())


@pytest.mark.parametrize("kid", IDS)
def test_cutoff_is_where_w_equals_the_cut(kid):
    for cut in (0.001, 0.1, 0.5, 0.9):
        q = W._q_cut(cut, kid)
        assert W._kernel_w(q, kid) == pytest.approx(cut, rel=1e-12)
        assert W._kernel_w(q * (1 - 1e-9), kid) > cut > W._kernel_w(q * (1 + 1e-9), kid)


@pytest.mark.parametrize("kid", IDS)
def test_derivatives_match_finite_differences(kid):
    h = 1e-5
    for q in (0.1, 0.7, 1.5, 3.0):
        w = W._kernel_w(q, kid)
        d1 = (W._kernel_w(q + h, kid) - W._kernel_w(q - h, kid)) / (2 * h)
        d2 = (W._kernel_w(q + h, kid) - 2 * w + W._kernel_w(q - h, kid)) / h ** 2
        assert W.kernel_dw_dq(w, kid) == pytest.approx(d1, rel=1e-7)
        assert W.kernel_d2w_dq2(w, kid) == pytest.approx(d2, rel=1e-4)


def test_the_known_kernels_have_the_c_library_ids():
    assert W.KERNEL_IDS == {"gaussian": 0, "bisquare": 1}
    assert W._kernel_w(2.0, W.GAUSSIAN) == math.exp(-1.0)
    assert W._kernel_w(2.0, W.BISQUARE) == 0.25
    for name, kid in W.KERNEL_IDS.items():
        assert W.kernel_name(float(kid)) == name
        assert W.kernel_id(name) == kid
        assert LWPR(2, kernel=name)._prm[L.P_KERNEL] == kid
    with pytest.raises(ValueError, match="bisquare"):
        W.kernel_id("cauchy")
    with pytest.raises(ValueError, match="unknown kernel id"):
        W.kernel_name(2.0)
    with pytest.raises(ValueError, match="kernel must be one of"):
        LWPR(2, kernel="cauchy")


@pytest.mark.parametrize("cls", [LWPR, RLWPR])
def test_an_unknown_kernel_id_is_an_error_and_changes_nothing(cls):
    rng = np.random.default_rng(0)
    m = cls(2, 1)
    for x in rng.uniform(-1, 1, (50, 2)):
        m.update(x, np.array([x.sum()]))
    m._prm[L.P_KERNEL] = 7.0  # no such kernel (a corrupted parameter vector)
    before = {k: v.copy() for k, v in m._state().items()}
    with pytest.raises(ValueError, match="unknown kernel id"):
        m.update(np.zeros(2), np.zeros(1))
    with pytest.raises(ValueError, match="unknown kernel id"):
        m.predict(np.zeros(2)) if cls is LWPR else m.predict_one(np.zeros(2))
    for k, v in m._state().items():
        np.testing.assert_array_equal(v, before[k], err_msg=k)


def test_layout_named_fields_agree_with_the_array_and_prm():
    for args in ((1, 1, 0, L.LM_PLS, 0), (3, 2, 2, L.LM_RLS, 4), (5, 3, 1, L.LM_PLS, 8)):
        n, n_out = args[0], args[1]
        lay = L.make_layout(*args)
        lo = L.layout_of(lay)
        for slot, name, *_ in L.LAYOUT_TABLE:
            assert getattr(lo, name) == lay[slot]
        for name, _ in L.PRM_TAIL:
            assert getattr(lo, name) == L.prm_slice(name, n, n_out).start
        assert lo.prm_size == L.prm_size(n, n_out) == L.prm_slice("norm_out", n, n_out).stop
        # F fields of the model's type tile the row after the scalars, without overlap
        spans = sorted((getattr(lo, name), size(n, lo.m, lo.nb_max))
                       for _, name, region, size in L.LAYOUT_TABLE
                       if region == "F" or region == ("F:pls" if lo.lm == L.LM_PLS else "F:rls"))
        end = L.N_SCALARS
        for off, size in spans:
            assert off == end
            end += size
        assert end == lo.stride


def test_kernel_bodies_spell_out_no_offsets():
    """Helpers read named offsets (L.<field>): no `lay[...]`, N_PARAMS or S_HIST + m."""
    pat = re.compile(r"lay\[|N_PARAMS|S_HIST \+|_prm_off")
    for f in Path(K.__file__).parent.glob("*.py"):
        for i, line in enumerate(f.read_text().splitlines(), 1):
            assert not pat.search(line), f"{f.name}:{i}: {line.strip()}"
