"""The methods of every network class that belong to the modules above :mod:`rlwpr.network`.

``save`` is :mod:`rlwpr.io`'s, ``rules`` and ``to_fis`` are :mod:`rlwpr.fuzzy`'s. Those
modules build networks and so import :mod:`rlwpr.network`; were these methods defined
there, ``network`` would have to import ``io`` and ``fuzzy`` back — an import cycle. So
the concrete classes (:class:`rlwpr.LWPR`, :class:`rlwpr.RFWR`, :class:`rlwpr.RLWPR`)
take them from :class:`SaveAndRules`, and ``io`` / ``fuzzy`` find the classes by name in
:data:`rlwpr.network.NETWORK_CLASSES`. The import graph (tested in
``tests/test_imports.py``): network ← io, fuzzy ← _mixins ← lwpr, recurrent.
"""

from __future__ import annotations

from typing import Any

from . import io
from .fuzzy import extract_rules, to_fis


class SaveAndRules:
    """``save`` (rlwpr.io), ``rules`` and ``to_fis`` (rlwpr.fuzzy) of a network."""

    def rules(self, output: int = 0, **kwargs: Any) -> Any:
        """The rule base of one output as a first-order TSK system (tsk.md);
        see :func:`rlwpr.fuzzy.extract_rules`."""
        return extract_rules(self, output=output, **kwargs)  # type: ignore[arg-type]

    def to_fis(self, output: int = 0, path: Any = None, **kwargs: Any) -> str:
        """The rule base of one output as MATLAB Fuzzy Logic Toolbox ``.fis``
        text (Sugeno); also written to ``path`` if given. See :func:`rlwpr.fuzzy.to_fis`."""
        return to_fis(self, output=output, path=path, **kwargs)

    def save(self, path: Any, format: str = "npz") -> None:
        """Save to a versioned, code-free ``.npz`` file (see :mod:`rlwpr.io`), or with
        ``format="lwpr-binary"`` / ``"lwpr-xml"`` as the LWPR C library's model file
        (LWPR only; see :mod:`rlwpr.lwpr_c`)."""
        io.save(self, path, format=format)  # type: ignore[arg-type]
