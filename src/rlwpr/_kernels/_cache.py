"""numba's on-disk cache, keyed on the source of the whole kernel package.

numba validates a cached function by a hash of the *one* file that defines it
(and the function's own bytecode). The kernels inline helpers from other
modules (``inline="always"``) and freeze the constants of :mod:`rlwpr._layout`
into the compiled code, so an edit of a helper module or of the layout would
leave a stale compiled entry point in ``__pycache__`` that numba would still
load. :func:`package_jit` gives every kernel a cache whose source stamp is a
hash of a set of files (here: every ``.py`` of this package and
``_layout.py``): any edit of any of them invalidates every cached kernel.

The cache files stay where numba puts them (``__pycache__`` next to the
source, or ``NUMBA_CACHE_DIR``); only the freshness check changes.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, ClassVar

from numba import njit
from numba.core import caching


def source_hash(files: Iterable[str | Path]) -> str:
    """SHA-256 over the names and contents of ``files`` (in name order: independent of the
    order given and of where the package is installed)."""
    h = hashlib.sha256()
    for f in sorted((Path(p) for p in files), key=lambda p: (p.name, str(p))):
        h.update(f.name.encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def _stamped(base: type, stamp: str) -> type:
    """``base`` (a numba cache locator) with ``stamp`` as its source stamp."""

    class Locator(base):  # type: ignore[misc, valid-type]
        def get_source_stamp(self) -> Any:
            return ("rlwpr-package", stamp)

    Locator.__name__ = Locator.__qualname__ = f"Package{base.__name__}"
    return Locator


def package_cache(files: Iterable[str | Path]) -> type:
    """A numba ``FunctionCache`` class whose entries are valid while ``files`` are unchanged."""
    stamp = source_hash(files)

    class Impl(caching.CompileResultCacheImpl):
        _locator_classes: ClassVar[list[type]] = [
            _stamped(c, stamp) for c in (caching.UserProvidedCacheLocator,
                                         caching.InTreeCacheLocator, caching.UserWideCacheLocator)]

    class PackageFunctionCache(caching.FunctionCache):
        _impl_class = Impl

    PackageFunctionCache.stamp = stamp  # type: ignore[attr-defined]
    return PackageFunctionCache


def package_jit(files: Iterable[str | Path]) -> Callable[..., Any]:
    """A ``numba.njit`` whose ``cache=True`` uses :func:`package_cache` of ``files``."""
    cache_class = package_cache(files)

    def jit(**options: Any) -> Callable[[Callable[..., Any]], Any]:
        cache = options.pop("cache", False)

        def wrap(func: Callable[..., Any]) -> Any:
            disp = njit(**options)(func)
            if cache:
                disp._cache = cache_class(disp.py_func)
            return disp

        return wrap

    return jit
