"""The article of a model's name in messages ("an LWPR", not "a LWPR")."""

import pytest

from rlwpr._text import with_article


@pytest.mark.parametrize("name, want", [
    ("LWPR", "an LWPR"), ("RLWPR", "an RLWPR"), ("RFWR", "an RFWR"), ("SSGPR", "an SSGPR"),
    ("SemiparametricDynamics", "a SemiparametricDynamics"), ("Robot", "a Robot"),
    ("list", "a list"), ("int", "an int"),
    ("GP", "a GP"), ("EKF", "an EKF"),
])
def test_with_article(name, want):
    assert with_article(name) == want
