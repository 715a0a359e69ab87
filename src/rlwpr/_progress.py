"""A minimal terminal progress bar (no third-party dependency).

Writes to stderr, redraws at most every ``min_interval`` seconds, and is silent
when ``enabled`` is False (tests, ``--quiet``). The count shown never passes the
total: work that overshoots it (RLWPR learns whole movements, so its last one
may end past the requested presentations) shows as 100 %; the caller reports
the exact amount done.
"""

from __future__ import annotations

import sys
import time
from types import TracebackType


class Progress:
    """Progress bar used as a context manager: ``with Progress(n, "train") as p: p.update(k)``."""

    def __init__(
        self, total: int, desc: str = "", enabled: bool = True, min_interval: float = 0.2
    ) -> None:
        self.total = max(int(total), 1)
        self.desc = desc
        self.enabled = enabled
        self.min_interval = min_interval
        self.count = 0
        self._t0 = time.perf_counter()
        self._last = 0.0
        # a log file (not a terminal) gets a plain line every few seconds, not redraws
        self._tty = sys.stderr.isatty()
        if not self._tty:
            self.min_interval = max(min_interval, 5.0)

    def update(self, k: int = 1) -> None:
        """Advance by ``k`` steps and redraw if enough time has passed."""
        self.count += k
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last >= self.min_interval or self.count >= self.total:
            self._last = now
            self._draw(now)

    def _draw(self, now: float) -> None:
        self._drawn = self.count
        shown = min(self.count, self.total)
        frac = shown / self.total
        elapsed = now - self._t0
        eta = f"{elapsed / frac - elapsed:6.1f}s" if frac > 0 else "     ?"
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        sys.stderr.write(
            f"{chr(13) if self._tty else ''}{self.desc} [{bar}] {100 * frac:5.1f}% "
            f"{shown}/{self.total} {elapsed:6.1f}s eta {eta}"
            f"{'' if self._tty else chr(10)}"
        )
        sys.stderr.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self.enabled:
            if self.count != getattr(self, "_drawn", -1):
                self._draw(time.perf_counter())
            if self._tty:
                sys.stderr.write("\n")
            sys.stderr.flush()
