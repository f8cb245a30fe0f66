"""Colours of the pictures: the utilisation scale, checked RGB triples, meshcat materials.

Colours are RGB triples in [0, 1]. :func:`utilisation_color` maps a load
ratio (joint torque over its limit, friction use) onto the scale every
picture shares: neutral grey while lightly loaded, then amber and red at the
limit. :func:`as_rgb`, :func:`hex_code` and :func:`material` turn user
colours into the numbers and materials meshcat sends to three.js.
"""

from __future__ import annotations

from collections.abc import Sequence

import meshcat.geometry as mg
import numpy as np

from statics.exceptions import InvalidValueError
from statics.validation import as_array

#: An RGB triple in [0, 1].
Color = Sequence[float] | np.ndarray

#: Utilisation up to which :func:`utilisation_color` stays neutral grey.
NEUTRAL_BELOW = 0.3
#: The neutral colour of lightly loaded links (and of unloaded contacts).
NEUTRAL_COLOR = (0.72, 0.73, 0.75)
_SCALE_U = (0.0, NEUTRAL_BELOW, 0.65, 1.0)
_SCALE_RGB = np.array([NEUTRAL_COLOR, NEUTRAL_COLOR, (1.0, 0.72, 0.0), (0.9, 0.0, 0.0)])


def utilisation_color(u: float, neutral: Color = NEUTRAL_COLOR) -> tuple[float, float, float]:
    """RGB colour of a utilisation ratio ``u`` (clipped to [0, 1]).

    ``neutral`` (light grey) up to :data:`NEUTRAL_BELOW` (30 %), so that a
    lightly loaded robot keeps its shaded shape; then linearly to amber at
    65 % and red at 100 %: saturated only near the limit.
    """
    u = float(np.clip(as_array("u", u, ()), 0.0, 1.0))
    stops = np.vstack([as_rgb("neutral", neutral), as_rgb("neutral", neutral), _SCALE_RGB[2:]])
    r, g, b = (float(np.interp(u, _SCALE_U, channel)) for channel in stops.T)
    return (r, g, b)


def as_rgb(name: str, color: Color) -> np.ndarray:
    """``color`` as a (3,) float array, checked.

    Raises:
        ShapeError, NonFiniteError: not three finite numbers.
        InvalidValueError: a component outside [0, 1] (``name`` says which argument).
    """
    rgb = as_array(name, color, (3,))
    if np.any((rgb < 0.0) | (rgb > 1.0)):
        raise InvalidValueError(name, tuple(rgb), "RGB components in [0, 1]")
    return rgb


def hex_code(rgb: np.ndarray) -> int:
    """The 24-bit ``0xRRGGBB`` integer of a checked RGB triple (three.js's colour number)."""
    r, g, b = np.round(255 * rgb).astype(int)
    return int(r) << 16 | int(g) << 8 | int(b)


def material(color: Color, opacity: float = 1.0, **kwargs: object) -> mg.GenericMaterial:
    """Phong material, or for a translucent surface a matte one that hides nothing behind it.

    ``kwargs`` are further three.js material properties (``shininess``,
    ``wireframe``, ``depthTest``...). A translucent material does not write
    the depth buffer, so the meshes behind it still show.

    Raises:
        InvalidValueError: ``opacity`` outside (0, 1], or a colour outside [0, 1].
    """
    if not 0.0 < opacity <= 1.0:
        raise InvalidValueError("opacity", opacity, "a number in (0, 1]")
    kind = mg.MeshPhongMaterial
    if opacity < 1.0:
        kind, kwargs["depthWrite"] = mg.MeshLambertMaterial, False
    return kind(color=hex_code(as_rgb("color", color)), opacity=float(opacity), **kwargs)
