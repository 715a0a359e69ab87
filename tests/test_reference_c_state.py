"""The whole state after the C library's S1 stream equals the state the library wrote.

``tests/data/lwpr-c/files/S1_cross_prune.bin`` is the library's ``lwpr_write_binary``
after it learned the S1 trace's 8,000 samples (hundreds of prunes, projection growth,
metric learning). Replaying the same stream through ``rlwpr.LWPR`` must leave every
receptive field where the library left it — a check of every field, not only of RF
counts and outputs (``test_reference_c.py``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import rlwpr
from rlwpr import LWPR

DATA = Path(__file__).parent / "data" / "lwpr-c"
# not in the C format (n_seen), or informative only and stored differently (w: the last
# activation; the library keeps it for every RF, we only for the RFs updated)
SKIP = {"n_seen", "w"}


def test_state_after_the_stream_equals_the_library_file():
    z = np.load(DATA / "S1_cross_prune.npz", allow_pickle=False)
    params = json.loads(str(z["params"]))
    ours = LWPR(z["X"].shape[1], z["Y"].shape[1], **params, norm_in=z["norm_in"],
                norm_out=z["norm_out"])
    for x, y in zip(z["X"], z["Y"], strict=True):
        ours.update(x, y)
    lib = rlwpr.load(DATA / "files" / "S1_cross_prune.bin")
    assert list(ours.num_rfs) == list(lib.num_rfs) == [48]
    a, b = ours.receptive_fields(0), lib.receptive_fields(0)
    assert set(a) == set(b)
    compared = 0
    for key in sorted(set(a) - SKIP):
        va, vb = np.asarray(a[key]), np.asarray(b[key])
        assert va.shape == vb.shape, key
        if va.dtype.kind in "biu":
            assert np.array_equal(va, vb), key
        else:  # rounding only: measured ≤ 1.2e-10 relative (P, U), most fields ~1e-13
            scale = max(1.0, float(np.max(np.abs(vb))))
            assert np.allclose(va, vb, rtol=1e-8, atol=1e-10 * scale), key
        compared += 1
    assert compared >= 15  # centre, D, M, alpha, beta0, U, P, beta, statistics, ...
    P = z["probe"]
    assert np.max(np.abs(ours.predict(P) - lib.predict(P))) < 1e-10
