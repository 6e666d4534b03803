"""``handover-drake show-scene``: build the dual-arm scene and summarize it or draw it in Meshcat.

Without ``--meshcat`` the scene is built (no network, no server) and a summary of model instances,
bodies, joints, actuators, the controller frames and the default poses is printed.  With
``--meshcat`` the default configuration is drawn in a local Meshcat server, which stays up for
``--duration`` seconds so it can be looked at in a browser.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from handover_drake.scene.plant import Scene, SceneConfig, make_scene_diagram

__all__ = ["register", "run", "summarize"]


def register(subparsers) -> None:
    """Add the ``show-scene`` sub-command to ``subparsers`` (from ``add_subparsers``)."""
    parser = subparsers.add_parser(
        "show-scene",
        help="build the two-arm hand-over scene; print a summary or draw it in Meshcat",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--meshcat",
        action="store_true",
        help="draw the scene in a local Meshcat server (needs DRAKE_ALLOW_NETWORK to allow meshcat)",
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=10.0,
        metavar="S",
        help="with --meshcat: seconds to keep the server up before exiting (default: 10)",
    )
    parser.set_defaults(func=run)


def _fmt(v) -> str:
    return np.array2string(np.asarray(v), precision=4, suppress_small=True, separator=", ")


def summarize(scene: Scene, plant_context) -> str:
    """Human-readable summary of ``scene`` (instances, bodies, joints, frames at ``plant_context``)."""
    plant = scene.plant
    inspector = scene.scene_graph.model_inspector()
    lines = [
        f"positions: {plant.num_positions()}  velocities: {plant.num_velocities()}  "
        f"actuators: {plant.num_actuators()}  geometries: {inspector.num_geometries()}  "
        f"time_step: {plant.time_step()} s",
    ]
    for instance in (scene.left_arm, scene.right_arm, scene.table, scene.box):
        name = plant.GetModelInstanceName(instance)
        bodies = [plant.get_body(b).name() for b in plant.GetBodyIndices(instance)]
        joints = [
            f"{plant.get_joint(j).name()} ({plant.get_joint(j).type_name()})"
            for j in plant.GetJointIndices(instance)
        ]
        mass = plant.CalcTotalMass(plant_context, [instance])
        lines.append(f"[{name}] mass {mass:.3f} kg")
        lines.append(f"  bodies: {', '.join(bodies)}")
        lines.append(f"  joints: {', '.join(joints)}")
    lines.append("frames (world position | world z axis):")
    for label, frame in [
        ("left paddle_contact", scene.left_paddle_contact),
        ("right paddle_contact", scene.right_paddle_contact),
        ("box grasp_left", scene.grasp_left),
        ("box grasp_right", scene.grasp_right),
        ("box marker_left", scene.marker_left),
        ("box marker_right", scene.marker_right),
    ]:
        X = frame.CalcPoseInWorld(plant_context)
        lines.append(
            f"  {label:22s} {_fmt(X.translation())} | {_fmt(X.rotation().matrix()[:, 2])}"
        )
    lines.append(f"q0 left : {_fmt(scene.q0[:7])}")
    lines.append(f"q0 right: {_fmt(scene.q0[7:])}")
    lines.append(f"hand-over zone centre: {_fmt(scene.handover_zone_centre)}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Handler of ``show-scene``; returns the exit code."""
    meshcat = None
    if args.meshcat:
        from pydrake.geometry import Meshcat

        meshcat = Meshcat()
    diagram, scene = make_scene_diagram(SceneConfig(), meshcat=meshcat)
    context = diagram.CreateDefaultContext()
    plant_context = scene.plant.GetMyContextFromRoot(context)
    print(summarize(scene, plant_context))
    if meshcat is not None:
        diagram.ForcedPublish(context)
        print(f"Meshcat: {meshcat.web_url()}  (up for {args.duration:g} s)", flush=True)
        time.sleep(max(0.0, args.duration))
    return 0
