"""Markdown rows shared by the A/B timing benchmarks (c_library_ab.py, call_overhead.py)."""

from __future__ import annotations

import statistics
from collections.abc import Sequence


def ratio_row(label: str, ref: Sequence[float], new: Sequence[float]) -> str:
    """``| label | median ref | median new | median of new/ref per round | range |``
    for per-round times [µs] (paired by round)."""
    ratios = [b / a for a, b in zip(ref, new, strict=True)]
    return (f"| {label} | {statistics.median(ref):.2f} | {statistics.median(new):.2f} | "
            f"{statistics.median(ratios):.2f} | {min(ratios):.2f}-{max(ratios):.2f} |")
