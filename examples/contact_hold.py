"""Contact phase u1 in Meshcat: hold the box by friction, take three 20 N pushes, carry it.

    python examples/contact_hold.py [--html out/contact_hold.html] [--realtime 1.0]

Opens a Meshcat server (its URL is printed), simulates 14.5 s (hold 0-5 s; pushes along +x,
+y, -z at 5, 7, 9 s; a 0.3 m minimum-jerk carry from 11 s) and prints the box error, the
squeeze per paddle (from Drake's contact results) over the friction minimum, every 0.5 s.
With ``--html`` it also writes a self-contained replay.
"""

import argparse
import sys

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator

from handover_drake.contact.hold_bench import build_contact_simulation
from handover_drake.contact.spatial_force_pulses import ForcePulse

F_MIN = 2.5 * 9.81 / (2 * 0.6)  # friction minimum per paddle [N]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--html", help="write a Meshcat replay here")
    parser.add_argument("--realtime", type=float, default=0.0, help="target real-time rate")
    args = parser.parse_args(argv)

    meshcat = Meshcat()
    print(f"Meshcat: {meshcat.web_url()}")
    pushes = [ForcePulse(5.0, 0.3, (20, 0, 0)), ForcePulse(7.0, 0.3, (0, 20, 0)),
              ForcePulse(9.0, 0.3, (0, 0, -20))]
    sim = build_contact_simulation(pushes=pushes, carry_offset=(0.18, 0.0, -0.24),
                                   carry_start=11.0, carry_duration=2.5, meshcat=meshcat)
    plant = sim.scene.plant
    simulator = Simulator(sim.diagram)
    simulator.set_target_realtime_rate(args.realtime)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    box = plant.GetBodyByName("box", sim.scene.box)
    paddles = [plant.GetBodyByName("paddle", arm).index() for arm in sim.scene.arm_instances]
    visualizer = sim.diagram.GetSubsystemByName("meshcat_visualizer(visualizer)")
    visualizer.StartRecording()
    command_context = sim.trajectory.CreateDefaultContext()
    for t in np.arange(0.5, 14.5 + 1e-9, 0.5):
        simulator.AdvanceTo(t)
        command_context.SetTime(t)
        desired = sim.trajectory.GetOutputPort("pose").Eval(command_context)[4:]
        error = np.linalg.norm(box.EvalPoseInWorld(plant_context).translation() - desired)
        results = plant.get_contact_results_output_port().Eval(plant_context)
        normal = [0.0, 0.0]
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            for k, paddle in enumerate(paddles):
                if {info.bodyA_index(), info.bodyB_index()} == {paddle, box.index()}:
                    normal[k] += abs(info.contact_force() @ info.point_pair().nhat_BA_W)
        push = sim.pushes.force_at(t - 0.25)
        print(f"t = {t:5.2f} s  box error {1e3 * error:6.2f} mm  squeeze / minimum "
              f"{normal[0] / F_MIN:.2f} {normal[1] / F_MIN:.2f}  push {push}")
    visualizer.StopRecording()
    visualizer.PublishRecording()
    if args.html:
        with open(args.html, "w") as f:
            f.write(meshcat.StaticHtml())
        print(f"wrote {args.html}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
