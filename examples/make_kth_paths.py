"""Make the recorded giver and taker, ``diagrams/givers/kth_baton.csv`` and ``kth_take.csv``, from the KTH hand-over sample.

    python examples/make_kth_paths.py [--out diagrams/givers/kth_baton.csv] [--take-out diagrams/givers/kth_take.csv]

Source: the one hand-over of the Handovers@RPL data set (KTH, MIT licence) kept in
``tests/data/kth-handover-sample``: the baton's pose at 120 Hz (sample k at t = k / 120 s) and
the taker's grip force (-Fz of ``Wrench_taker_saved.csv``).  The giver's path is the baton's path
*before* the taker holds it: rows up to and including the first sample whose grip force exceeds
2 N (t = 3.208 s, sample 385), where the hand-over point is.  The taker's path is the baton's path *from* that sample on, while
the taker still grips it (up to its last sample with grip force above 2 N), with its time
starting at 0: a real take (``taker.path``).

The recording's quaternion columns q0..q3 are written as qx, qy, qz, qw: the data set does not
say its order, and this is ROS's (geometry_msgs x, y, z, w), in which the baton's orientation is
close to the identity throughout (q3 is about -1); the other reading (q0 = w) would have it
turned half a turn about z.  The positions are copied digit for digit.

It prints the figures quoted in diagrams/givers/README.md, from
:class:`~handover_drake.handover.recorded_path.RecordedPath` (align "none", time scale 1):
the baton's speed at the grip instant on the smoothed path (the path's last sample: 0.157 m/s;
smoothing the whole recording, which sees past the grip, gives 0.133 m/s there), and the
path's peak speed (0.630 m/s, at t = 2.55 s, mid-pass); and the take's length, its first
0.3 s of motion and its peak speed.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from handover_drake.handover.recorded_path import RecordedPath, RecordedPathConfig, load_path_csv
from handover_drake.sensing.recording import load_pose_csv, load_wrench_csv

REPO = Path(__file__).resolve().parent.parent
SAMPLE = REPO / "tests" / "data" / "kth-handover-sample"
RATE = 120.0
"""The sample's rate [Hz] (its timestamps are implicit)."""
GRIP_THRESHOLD = 2.0
"""Grip force at which the taker counts as holding the baton [N] (the sample's README)."""


def grip_index(grip_force: np.ndarray) -> int:
    """The first sample whose grip force exceeds :data:`GRIP_THRESHOLD`."""
    above = np.flatnonzero(grip_force > GRIP_THRESHOLD)
    if above.size == 0:
        raise SystemExit(f"the grip force never exceeds {GRIP_THRESHOLD} N")
    return int(above[0])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "diagrams" / "givers" / "kth_baton.csv",
                        help="CSV to write")
    parser.add_argument("--take-out", type=Path, default=REPO / "diagrams" / "givers" / "kth_take.csv",
                        help="CSV of the take to write")
    args = parser.parse_args(argv)

    baton = load_pose_csv(SAMPLE / "baton_pose_saved.csv", RATE)
    grip_force = load_wrench_csv(SAMPLE / "Wrench_taker_saved.csv", RATE).grip_force
    grip = grip_index(grip_force)
    let_go = int(np.flatnonzero(grip_force > GRIP_THRESHOLD)[-1]) + 1  # after the taker's last grip sample
    write_rows(args.out, baton.poses, range(grip + 1), first=0)
    write_rows(args.take_out, baton.poses, range(grip, let_go), first=grip)

    t, p, _ = load_path_csv(args.out)
    path = RecordedPath(t, p, RecordedPathConfig(file=str(args.out), align="none"))
    whole = RecordedPath(baton.t, baton.position, RecordedPathConfig(file="whole recording", align="none"))
    peak, peak_time = path.peak_speed()
    print(f"wrote {args.out}: {grip + 1} rows, t = 0 to {grip / RATE:.3f} s (grip force > {GRIP_THRESHOLD:g} N "
          f"from sample {grip})")
    print(f"speed at the grip instant (smoothed path's end): {path.speed_at(path.duration):.3f} m/s; "
          f"smoothing the whole recording: {whole.speed_at(grip / RATE):.3f} m/s")
    print(f"peak speed: {peak:.3f} m/s at t = {peak_time:.2f} s")

    t, p, _ = load_path_csv(args.take_out)
    take = RecordedPath(t, p, RecordedPathConfig(file=str(args.take_out), align="none"))
    early = take.at(0.3)[0] - take.start_position
    end = take.at(take.duration)[0] - take.start_position
    peak, peak_time = take.peak_speed()
    print(f"wrote {args.take_out}: {let_go - grip} rows, samples {grip} to {let_go - 1} (t = 0 to {t[-1]:.3f} s)")
    print(f"take: first 0.3 s {np.round(early, 3).tolist()} m, whole {np.round(end, 3).tolist()} m, "
          f"peak speed {peak:.3f} m/s at t = {peak_time:.2f} s")
    return 0


def write_rows(file: Path, poses, rows, first: int) -> None:
    """The CSV ``t,x,y,z,qw,qx,qy,qz`` of ``poses[rows]``, time from sample ``first``."""
    file.parent.mkdir(parents=True, exist_ok=True)
    with file.open("w", encoding="utf-8") as out:
        out.write("t,x,y,z,qw,qx,qy,qz\n")
        for k in rows:
            x, y, z, q0, q1, q2, q3 = poses[k]
            # repr: the shortest text that reads back as the same float, i.e. the source's digits.
            out.write(",".join([f"{(k - first) / RATE:.6f}"] + [repr(float(v)) for v in (x, y, z, q3, q0, q1, q2)]) + "\n")


if __name__ == "__main__":
    sys.exit(main())
