"""Meshcat pictures of grasps: static HTML with no server, or a live meshcat viewer.

The public face of the picture machinery; each name lives in the module of
its concept:

- :mod:`statics.pictures.window`: :class:`InProcessWindow` (the scene kept
  in this process, saved as static HTML without a server) and
  :func:`live_viewer` (a meshcat server, stopped on exit);
- :mod:`statics.pictures.scene`: :class:`Scene` (robots, objects, contact
  frames, friction cones, force and torque arrows, markers, labels, legend,
  camera), its :data:`GROUPS` and :data:`CAMERA_FOV_DEG`;
- :mod:`statics.pictures.colors`: :func:`utilisation_color`,
  :data:`NEUTRAL_COLOR`, :data:`NEUTRAL_BELOW` and the :data:`Color` type;
- :mod:`statics.pictures.screenshot`: :func:`screenshot` (headless chromium,
  offline).

Ready-made pictures of budgets and grasps are in :mod:`statics.pictures.scenes`.
"""

from statics.pictures.colors import NEUTRAL_BELOW, NEUTRAL_COLOR, Color, utilisation_color
from statics.pictures.scene import CAMERA_FOV_DEG, GROUPS, Scene
from statics.pictures.screenshot import screenshot
from statics.pictures.window import InProcessWindow, live_viewer

__all__ = [
    "CAMERA_FOV_DEG",
    "GROUPS",
    "NEUTRAL_BELOW",
    "NEUTRAL_COLOR",
    "Color",
    "InProcessWindow",
    "Scene",
    "live_viewer",
    "screenshot",
    "utilisation_color",
]
