"""Geometry with coal: rigid objects (shapes, mesh files, mass) and the contacts a robot's
collision geometry makes with them.

:mod:`statics.geometry.objects` holds :class:`RigidObject` and mesh reading;
:mod:`statics.geometry.detection` holds :func:`detect_contacts` and its result types.
"""

from statics.geometry.detection import (
    DEFAULT_TOLERANCE,
    ContactDetection,
    ContactStatus,
    DetectedContact,
    DetectionStatus,
    check_tolerance,
    detect_contacts,
)
from statics.geometry.objects import Proximity, RigidObject, ShapeKind, read_mesh_vertices

__all__ = [
    "DEFAULT_TOLERANCE",
    "ContactDetection",
    "ContactStatus",
    "DetectedContact",
    "DetectionStatus",
    "Proximity",
    "RigidObject",
    "ShapeKind",
    "check_tolerance",
    "detect_contacts",
    "read_mesh_vertices",
]
