"""Small helpers for the wording of messages."""

from __future__ import annotations


def with_article(name: str) -> str:
    """``name`` with its indefinite article: "an LWPR", "an RLWPR", "an RFWR", "an SSGPR",
    "a SemiparametricDynamics". An acronym (all capitals) is read
    letter by letter, so its article follows the sound of its first letter's name."""
    vowel = bool(name) and (name[0].upper() in "AEIOU"
                            or (name.isupper() and name[0] in "FHLMNRSX"))
    return ("an " if vowel else "a ") + name
