"""Simulated robots: rigid-body dynamics through Pinocchio (the optional ``robot`` extra).

``from rlwpr.robots import puma560``; ``robot = puma560()`` gives the PUMA 560
of the paper's experiments (consensus parameters); :func:`from_urdf` loads any
serial robot with the same interface (:class:`Robot`).
"""

from .dh import DHLink, build_dh_model
from .model import Robot, WrenchFrame
from .puma560 import PUMA560_LINKS, puma560
from .urdf import example_urdf, from_urdf, from_urdf_string, to_urdf

__all__ = [
    "PUMA560_LINKS",
    "DHLink",
    "Robot",
    "WrenchFrame",
    "build_dh_model",
    "example_urdf",
    "from_urdf",
    "from_urdf_string",
    "puma560",
    "to_urdf",
]
