"""The kernels run without numba's reference counting (docs/architecture.md,
"Inlining and reference counting"): a compiled prediction step holds no NRT call."""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path

import numpy as np
import pytest
from numba import njit
from numba.core.registry import CPUDispatcher

import rlwpr._kernels as K
from rlwpr import LWPR
from rlwpr._kernels import _config, predict

# allocating kernels that keep NRT on purpose (a scratch vector per call)
ALLOCATING = {"local_slopes"}


def _dispatchers():
    for path in sorted(Path(K.__file__).parent.glob("[a-z]*.py")):
        mod = importlib.import_module(f"rlwpr._kernels.{path.stem}")
        for name, obj in inspect.getmembers(mod):
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == mod.__name__:
                yield name, obj


def test_every_kernel_but_the_allocating_ones_is_compiled_without_nrt():
    if not _config._NO_NRT:
        pytest.skip("this numba has no _nrt option")
    seen = dict(_dispatchers())
    assert {"update", "predict_one", "_predict_output", "lm_fit", "_rf_q"} <= set(seen)
    with_nrt = {n for n, d in seen.items() if d.targetoptions.get("_nrt", True)}
    assert with_nrt == ALLOCATING


def test_the_compiled_prediction_step_has_no_reference_counting():
    """Compile a fresh copy of the per-output prediction (its loop over the active RFs,
    with every helper inlined) and read its LLVM IR: no NRT_incref / NRT_decref."""
    if not _config._NO_NRT:
        pytest.skip("this numba has no _nrt option")
    m = LWPR(2, 1, init_D=20.0)
    rng = np.random.default_rng(0)
    for x in rng.uniform(-1, 1, (200, 2)):
        m.update(x, np.array([np.sin(3 * x[0]) + x[1]]))
    opts = {k: v for k, v in _config._JIT.items() if k != "cache"}
    fresh = njit(**opts)(predict._predict_output.py_func)
    with_nrt = njit(**{**opts, "_nrt": True})(predict._predict_output.py_func)
    x = np.zeros(2)
    r0 = fresh(m._F, m._G, m._S, m._prm, m._lay, m._ws, 0, x, 0.001, False, True, True)
    r1 = with_nrt(m._F, m._G, m._S, m._prm, m._lay, m._ws, 0, x, 0.001, False, True, True)
    assert r0 == r1 and r0[2] > 0.0  # same prediction, RFs active

    def own_ir(d):
        ir = next(iter(d.inspect_llvm().values()))
        body, keep = [], False
        for line in ir.splitlines():
            if line.startswith("define"):
                keep = "_predict_output" in line
            if keep:
                body.append(line)
        return "\n".join(body)

    assert "NRT_incref" in own_ir(with_nrt)  # the check can fail
    assert "NRT_incref" not in own_ir(fresh) and "NRT_decref" not in own_ir(fresh)
