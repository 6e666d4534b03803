"""Both paddles reach a moving box with the free-space controller u2 (paper Appendix A).

The box is a free body pushed along a scripted straight path (0.2 m/s towards the arms, then a
smooth stop in the hand-over zone) by a stiff PD force (handover_drake.free_space.box_path_follower),
so the plant simulates it and motion capture (240 Hz, optional noise) measures it.  The arms run
VirtualObjectPlanner -> CentralizedIK -> JointImpedanceController and stop ``--standoff`` short of
the faces (no contact in this example).

    python examples/free_space_reach.py [--noise 0.005] [--meshcat] [--record OUT.html]
"""

import argparse
import sys

import numpy as np

from handover_drake.free_space.config import FreeSpaceConfig
from handover_drake.free_space.reach_bench import simulate_free_space_reach
from handover_drake.free_space.box_path_follower import ScriptedBoxPath


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--noise", type=float, default=0.0, help="mocap position noise std [m]")
    parser.add_argument("--seed", type=int, default=0, help="mocap noise seed")
    parser.add_argument("--speed", type=float, default=0.2, help="box cruise speed [m/s]")
    parser.add_argument("--standoff", type=float, default=0.004, help="paddle-face gap at the end [m]")
    parser.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    parser.add_argument("--meshcat", action="store_true", help="draw in Meshcat (prints the URL)")
    parser.add_argument("--record", metavar="OUT.html", help="save a self-contained Meshcat replay")
    args = parser.parse_args(argv)

    meshcat = None
    if args.meshcat or args.record:
        from pydrake.geometry import Meshcat

        meshcat = Meshcat()
        print(f"Meshcat: {meshcat.web_url()}")
    path = ScriptedBoxPath(speed=args.speed)
    result = simulate_free_space_reach(
        FreeSpaceConfig(standoff=args.standoff),
        path=path,
        noise_std=args.noise,
        seed=args.seed,
        duration=args.duration,
        meshcat=meshcat,
        record=bool(args.record),
    )
    if args.record:
        with open(args.record, "w") as f:
            f.write(meshcat.StaticHtml())
        print(f"recording saved to {args.record}")

    e = np.linalg.norm(result.paddle_position - result.grasp_position, axis=2)
    ev = np.linalg.norm(result.paddle_velocity - result.grasp_velocity, axis=2)
    print(f"simulated {result.t[-1]:.2f} s in {result.wall_time:.2f} s wall; box stops at {result.box_stop_time:.2f} s")
    print(" t [s]  gamma  |e_L| mm  |e_R| mm  |ev_L| mm/s  |ev_R| mm/s")
    for k in range(0, len(result.t), max(1, len(result.t) // 20)):
        print(
            f"{result.t[k]:6.2f}  {result.coordination[k, 0]:5.3f}  {e[k, 0] * 1e3:8.1f}  {e[k, 1] * 1e3:8.1f}"
            f"  {ev[k, 0] * 1e3:11.1f}  {ev[k, 1] * 1e3:11.1f}"
        )
    stop = result.t <= result.box_stop_time
    for name, i in (("left", 0), ("right", 1)):
        bad = np.nonzero(stop & (e[:, i] >= 0.01))[0]
        t_arrive = result.t[bad[-1] + 1] if len(bad) else 0.0
        print(f"{name} paddle within 1 cm of its grasp point from {t_arrive:.2f} s on")
    print(f"closest arm-arm distance {result.arm_arm_distance.min():.3f} m")
    if meshcat is not None and not args.record:
        input("press Enter to quit (Meshcat stays up until then) ")
    return 0


if __name__ == "__main__":
    sys.exit(main())
