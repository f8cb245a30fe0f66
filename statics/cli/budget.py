"""``statics budget``: the torque budget of a robot holding an object, as text, JSON and
a picture, optionally checked in MuJoCo."""

from __future__ import annotations

import argparse

import robots
from robots.closing import close_hand
from statics.cli.common import EXIT_DOES_NOT_HOLD, exit_status, report_stream, serve, write_json
from statics.cli.parser import budget_options
from statics.cli.report import closing_dict, format_budget, format_closing, format_hold
from statics.geometry import DetectionStatus, RigidObject
from statics.manipulator.budget import torque_budget
from statics.pictures.scenes import budget_scene
from statics.sim.hold import simulate_hold


def run(args: argparse.Namespace) -> int:
    """Load the robot, close the hand on ``--object`` if given, budget, report (on stderr
    when ``--json -`` writes the document to stdout)."""
    out = report_stream(args)
    assembly = robots.load(args.robot)
    options = budget_options(args, assembly)
    q, held, closing, obj = assembly.q_grasp, None, None, None
    if args.object is not None:
        centre = assembly.place_object(assembly.q_grasp).wMo
        obj = RigidObject.parse(args.object, mass=options.object_mass).moved_to(centre)
        closing = close_hand(assembly, obj)
        print(format_closing(closing), file=out)
        if closing.detection.status is DetectionStatus.PENETRATION:
            print("The object intersects the hand deeper than the tolerance: no budget.", file=out)
            return EXIT_DOES_NOT_HOLD
        if not closing.detection.contacts:
            print("No fingertip touches the object: the hand cannot hold it.", file=out)
            return EXIT_DOES_NOT_HOLD
        q, held = closing.q, closing.held
    result = torque_budget(assembly, q, held, options)
    print(format_budget(result, fingers={t.name: t.joints for t in assembly.fingertips}), file=out)
    stays_held = True
    if args.simulate:
        hold = simulate_hold(assembly, result, obj=obj)
        print(format_hold(hold), file=out)
        stays_held = bool(hold)
    if args.json is not None:
        data = result.to_dict()
        if closing is not None:
            data["closing"] = closing_dict(closing)
        write_json(args, data)
    link_contacts = () if closing is None else closing.detection.link_contacts
    picture = {"camera": args.camera, "full_meshes": args.full_meshes}
    picture["link_contacts"] = link_contacts
    if args.html is not None:
        scene = budget_scene(assembly, result, obj, **picture)
        print(f"Wrote {scene.save_html(args.html)}", file=out)
    if args.serve:
        serve(lambda viewer: budget_scene(assembly, result, obj, viewer=viewer, **picture))
    return exit_status(result, stays_held)
