"""numba's on-disk cache of the kernels is keyed on the whole kernel package.

numba checks a cached function against its own source file only; the kernels
inline helpers from other modules, so an edit of a helper alone would leave a
stale compiled entry point. rlwpr._kernels._cache keys every kernel's cache on
a hash of the package (and the layout). The end-to-end test builds a tiny
package with an inlined helper in another module, edits only the helper, and
checks that the package-keyed entry point recompiles while numba's own cache
(the control) serves the stale code.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import rlwpr
from rlwpr import _kernels as K
from rlwpr import _layout
from rlwpr._kernels import _cache, _config

_HELPER = "from numba import njit\n\n\n@njit(inline='always')\ndef value():\n    return {v}\n"
_ENTRY = textwrap.dedent("""
    from pathlib import Path

    from numba import njit

    from rlwpr._kernels._cache import package_jit

    from .helper import value

    jit = package_jit(sorted(Path(__file__).parent.glob("*.py")))


    @jit(cache=True)
    def keyed():
        return value()


    @njit(cache=True)
    def plain():
        return value()
""")
_RUN = ("import pkg.entry as e; print(e.keyed(), e.plain(), e.keyed.stats.cache_hits.total(), "
        "e.plain.stats.cache_hits.total())")


def _run(root: Path) -> list[int]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), str(Path(rlwpr.__file__)
                                                                      .parents[1])])}
    env.pop("NUMBA_CACHE_DIR", None)  # the cache next to the sources (__pycache__)
    r = subprocess.run([sys.executable, "-c", _RUN], cwd=root, env=env, capture_output=True,
                       text=True, timeout=300, check=True)
    return [int(v) for v in r.stdout.split()]


def test_an_edited_helper_module_invalidates_the_cached_entry_point(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "helper.py").write_text(_HELPER.format(v=1))
    (pkg / "entry.py").write_text(_ENTRY)
    assert _run(tmp_path) == [1, 1, 0, 0]  # compiled, nothing cached yet
    assert _run(tmp_path) == [1, 1, 1, 1]  # both served from the cache
    (pkg / "helper.py").write_text(_HELPER.format(v=2))  # entry.py untouched
    keyed, plain, keyed_hits, plain_hits = _run(tmp_path)
    assert (keyed, keyed_hits) == (2, 0), "the package-keyed cache served a stale kernel"
    # the control: numba's own key sees only entry.py and serves the stale code (if this
    # starts failing, numba tracks dependencies itself and _cache may be retired)
    assert (plain, plain_hits) == (1, 1)


def test_the_kernels_cache_is_keyed_on_the_package_and_the_layout(tmp_path):
    files = [*sorted(Path(K.__file__).parent.glob("*.py")), Path(_layout.__file__)]
    stamp = _cache.source_hash(files)
    for kernel in (K.update, K.update_batch, K.predict_one, K.predict_batch, K.jacobian,
                   K.local_slopes, K.reset_recurrence, K.rebuild_neighbours, K.new_rf):
        assert kernel._cache.stamp == stamp
        assert kernel._cache._impl.locator.get_source_stamp() == ("rlwpr-package", stamp)
    assert {Path(f) for f in _config._SOURCES} == set(files)
    # any byte of any of these files changes the stamp
    copies = []
    for f in files:
        c = tmp_path / f.name
        c.write_bytes(f.read_bytes())
        copies.append(c)
    assert _cache.source_hash(copies) == stamp
    copies[3].write_bytes(copies[3].read_bytes() + b"\n")
    assert _cache.source_hash(copies) != stamp


_FIRST_CALLS = textwrap.dedent("""
    import numpy as np
    from rlwpr import LWPR, network
    from rlwpr import _kernels as K

    def compiled():
        return [name for name in network._ENTRY_NAMES if getattr(K, name).signatures]

    m = LWPR(2, 1)
    m.update(np.zeros(2), np.zeros(1), out=np.empty(1))
    print(compiled())
    import threading
    m.predict(np.zeros(2), out=np.empty(1))  # this thread's first: its workspace is made
    t = threading.Thread(target=m.predict, args=(np.zeros(2),), kwargs={"out": np.empty(1)})
    t.start()
    t.join()
    print(compiled())
    from rlwpr.experiments.warmup import warm_up
    warm_up()
    print(compiled(), network._update_entry is network._compiled(0),
          network._plain_entry is network._compiled(3), network._one_entry is network._compiled(2))
""")


def test_each_entry_point_is_compiled_on_its_first_use_and_warm_up_compiles_all():
    """A first update compiles (or loads) the update's entry point alone, predict(x,
    out=) its own (its first call in a thread too: not predict_fast's), not
    predict_one's; warm_up() every one, bound to the hot path's globals. In a
    fresh process: the dispatchers' signatures are those compiled or loaded there."""
    env = {**os.environ, "PYTHONPATH": str(Path(rlwpr.__file__).parents[1])}
    r = subprocess.run([sys.executable, "-c", _FIRST_CALLS], capture_output=True, text=True,
                       env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0] == "['update_fast']"
    assert lines[1] == "['update_fast', 'predict_plain']"
    assert lines[2] == ("['update_fast', 'predict_fast', 'predict_one', 'predict_plain'] "
                        "True True True")
