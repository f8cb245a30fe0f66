"""``statics show``: a picture of the textbook's two-soft-finger box grasp."""

from __future__ import annotations

import argparse

import numpy as np

from statics.analysis.forces import contact_forces, gravity_wrench
from statics.cli.common import serve
from statics.model.grasp import box_grasp
from statics.pictures.scenes import grasp_scene


def run(args: argparse.Namespace) -> int:
    """The min-norm forces of the box grasp, printed and drawn."""
    grasp = box_grasp(0.5 * args.side, args.mu, args.gamma)
    w_ext = gravity_wrench(args.mass, np.eye(3))
    forces = contact_forces(grasp, w_ext)
    print(f"Seed box grasp, {args.side:g} m cube of {args.mass:g} kg: {forces.status.name}")
    for c, f in zip(grasp.contacts, forces.contact_forces):
        print(f"  {c.name}: f = {np.array2string(f, precision=3)} (contact frame, N and N m)")
    size = np.full(3, args.side)
    scene = grasp_scene(forces, "box", size)
    print(f"Wrote {scene.save_html(args.html)}")
    if args.serve:
        serve(lambda viewer: grasp_scene(forces, "box", size, viewer=viewer))
    return 0 if forces else 1
