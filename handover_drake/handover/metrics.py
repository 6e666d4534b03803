"""The figures of one hand-over run, computed from its logs (:func:`handover_metrics`)."""

import math

import numpy as np

from handover_drake.handover.handover_supervisor import Phase

SLIP_DISTANCE_M = 0.005
"""A slip: the box moved this far against the paddles while held [m]."""


def handover_metrics(t, logs, scenario) -> dict:
    """The run's figures from its logs.

    - ``placed_error_m``: distance of the final box centre from the place target.
    - ``tilt_deg``: final angle between the box's z axis and the vertical.
    - ``handed_over``: the person let go (after a steady contact mode).
    - ``dropped``: the box left both paddles for more than 50 ms while only the robots held it
      (carry to settle), or ended on a support more than 5 cm from the target.
    - ``switches`` (and ``switches_to_contact``, ``switches_to_free``): mode changes.
    - ``false_contact_s``: seconds in contact mode while Drake reports no paddle touching the box,
      before the release was commanded (after it, the time to confirm the break is
      ``release_delay_s``).
    - ``detection_delay_s``: from the first instant both paddles touch to the first switch to
      contact (negative: switched before touching).
    - ``release_delay_s``: from the last paddle leaving the box after the release command to the
      switch back to free.
    - ``gave_up``: the robots gave up waiting for contact (phase GAVE_UP: no contact within the
      task's ``approach_timeout`` of the box entering reach); the person keeps the box.
    - ``box_speed_at_touch_mps``: the box's speed at the first instant both paddles touch it
      (None if they never do): how much on the move the hand-over was.
    - ``slip_events``: how often the box moved more than :data:`SLIP_DISTANCE_M` against the
      paddles while they held it (both touching, from HOLD to SETTLE): the box centre relative
      to the midpoint of the two paddle contact points, against its value at the grasp or at the
      last event.
    - ``peak_free_space_force_n``: the largest normal force of either paddle on the box (Drake's
      contact results) while the mode is free, before the release was commanded: what u2 presses
      with before the criterion hands the box to u1, sampled at the log rate (the motion-capture
      rate; each sample is the largest force over the plant steps since the one before when the
      monitor's ``paddle_normal_force_peak`` was logged; 0 if no paddle touched in free mode).
    """
    dt = float(np.median(np.diff(t)))
    box = logs["box_state"]
    q, p = box[:4, -1], box[4:7, -1]
    target = np.asarray(scenario.task.place_position, dtype=float)
    placed_error = float(np.linalg.norm(p - target))
    w, x, y, z = q / np.linalg.norm(q)
    cos_tilt = 1.0 - 2.0 * (x * x + y * y)
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, cos_tilt))))
    mode = logs["mode"][0] >= 0.5
    touching = logs["paddle_in_contact"]
    both = (touching[0] > 0.5) & (touching[1] > 0.5)
    none = (touching[0] < 0.5) & (touching[1] < 0.5)
    phase = logs["phase"][0] if "phase" in logs else np.zeros_like(t)
    released = (phase >= Phase.RELEASE) & (phase <= Phase.RETREAT)  # after placing (not a give-up)
    changes = np.flatnonzero(mode[1:] != mode[:-1]) + 1
    to_contact = [k for k in changes if mode[k]]
    to_free = [k for k in changes if not mode[k]]
    robots_only = ((phase >= Phase.CARRY) & (phase <= Phase.SETTLE)) | (phase == Phase.PRESENT)
    lost = robots_only & none
    on_support = logs["box_on_support"][0] > 0.5
    handed_over = bool(np.any(logs["carrier_released"][0] > 0.5))
    # Dropped: the robots alone lost the box, or it ended on a support away from the target.
    dropped = bool(_longest_run(lost) * dt > 0.05 or (handed_over and on_support[-1] and placed_error > 0.05))
    first_both = np.flatnonzero(both)
    held = both & (phase >= Phase.HOLD) & (phase <= Phase.SETTLE)
    detection = None
    if to_contact and first_both.size:
        detection = float(t[to_contact[0]] - t[first_both[0]])
    release_delay = None
    if to_free and np.any(released):
        first_release = np.flatnonzero(released)[0]
        touching_after = np.flatnonzero(~none[first_release:])
        left = first_release + (touching_after[-1] + 1 if touching_after.size else 0)
        release_delay = float(t[to_free[-1]] - t[min(left, len(t) - 1)])
    return {
        "placed_error_m": placed_error,
        "tilt_deg": tilt,
        "handed_over": handed_over,
        "dropped": dropped,
        "switches": int(len(changes)),
        "switches_to_contact": len(to_contact),
        "switches_to_free": len(to_free),
        "false_contact_s": float(np.count_nonzero(mode & none & ~released) * dt),
        "detection_delay_s": detection,
        "release_delay_s": release_delay,
        "first_contact_time_s": float(t[to_contact[0]]) if to_contact else None,
        "peak_free_space_force_n": _peak_free_space_force(logs, mode, released),
        "gave_up": bool(np.any(phase == Phase.GAVE_UP)),
        "box_speed_at_touch_mps": float(np.linalg.norm(box[10:13, first_both[0]])) if first_both.size else None,
        "slip_events": slip_events(box[4:7], logs["paddle_positions"], held),
    }


def run_metrics(t, logs, scenario) -> dict:
    """A run's metrics: :func:`handover_metrics`; when it places the box,
    :func:`touchdown_metrics`; with a taker :func:`take_metrics` too (``dropped`` then counts a
    drop after the take's release as well) and ``taker_action``."""
    metrics = handover_metrics(t, logs, scenario)
    if scenario.task.finish == "place" and "support_normal_force" in logs:
        metrics.update(touchdown_metrics(t, logs, scenario))
    if scenario.taker is not None:
        take = take_metrics(t, logs, scenario.taker.pull_direction, scenario.taker.grip_point)
        metrics["dropped"] = metrics["dropped"] or take.pop("dropped")
        metrics.update(take, taker_action=scenario.taker.action)
    return metrics


def touchdown_metrics(t, logs, scenario) -> dict:
    """How the box was put down, from the phase, Drake's contact results (the monitor's
    ``box_on_support`` and ``support_normal_force``) and the box's true state:

    - ``touchdown_delay_s``: from the box's first contact with the table in LOWER to the end
      of LOWER (the detected touchdown, or the clock: ``touchdown.detect``); None if either
      does not happen.
    - ``touchdown_detected``: LOWER ended before its duration (by the detection).
    - ``touchdown_gap_m``: the true height of the box's bottom face (its lowest corner) over
      the table top at the end of LOWER [m]: above ``touchdown.contact_distance`` the
      detection was false.
    - ``false_touchdown``: detected with that gap above ``touchdown.contact_distance``.
    - ``peak_table_force_n``: the largest normal force of the table (any support but the
      paddles) on the box from LOWER's start to RETREAT's, at the log's samples [N].
    """
    phase = logs["phase"][0] if "phase" in logs else np.zeros_like(t)
    lowering = np.flatnonzero(phase == Phase.LOWER)
    figures = {"touchdown_delay_s": None, "touchdown_detected": False, "touchdown_gap_m": None,
               "false_touchdown": False, "peak_table_force_n": None}
    if not lowering.size:
        return figures
    start = lowering[0]
    after = np.flatnonzero(phase[start:] > Phase.LOWER)
    retreat = np.flatnonzero(phase[start:] >= Phase.RETREAT)
    stop = start + (retreat[0] if retreat.size else len(t) - start)
    figures["peak_table_force_n"] = float(logs["support_normal_force"][0, start:stop].max(initial=0.0))
    touch = np.flatnonzero(logs["box_on_support"][0, start:] > 0.5)
    if not after.size:
        return figures
    end = start + after[0]
    lower_time = float(t[end] - t[start])
    figures["touchdown_detected"] = bool(lower_time < scenario.task.lower_duration - 0.5 * float(np.median(np.diff(t))))
    figures["touchdown_gap_m"] = gap = _bottom_gap(logs["box_state"][:7, end], scenario)
    figures["false_touchdown"] = bool(figures["touchdown_detected"] and gap > scenario.touchdown.contact_distance)
    if touch.size:
        figures["touchdown_delay_s"] = float(t[end] - t[start + touch[0]])
    return figures


def _bottom_gap(pose, scenario) -> float:
    """Height of the box's lowest corner over the table's top plane [m], for a box pose
    [qw qx qy qz x y z]."""

    from handover_drake.rotations import quaternion_to_rotation
    from handover_drake.scene.plant import box_size

    rotation = np.reshape(quaternion_to_rotation(pose[:4]), (3, 3))
    half = 0.5 * np.asarray(box_size())
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    table = scenario.scene.table_pose.to_rigid_transform().inverse()
    heights = [table.multiply(rotation @ c + pose[4:7])[2] for c in corners]
    return float(min(heights))


def slip_events(box_position, paddle_positions, held, distance: float = SLIP_DISTANCE_M) -> int:
    """How often the box (centre, 3 x N) moved more than ``distance`` against the paddles
    (contact points, 6 x N: left then right) over the samples where ``held``: its offset from
    the paddles' midpoint is compared with the offset at the start of each held stretch or at
    the last event."""
    offset = box_position - 0.5 * (paddle_positions[:3] + paddle_positions[3:6])
    events, anchor = 0, None
    for k in range(offset.shape[1]):
        if not held[k]:
            anchor = None
        elif anchor is None:
            anchor = offset[:, k]
        elif np.linalg.norm(offset[:, k] - anchor) > distance:
            events += 1
            anchor = offset[:, k]
    return events


def _peak_free_space_force(logs, mode, released) -> float:
    """Max paddle normal force [N] over the samples in free mode before the release command.

    With the per-step peak (``paddle_normal_force_peak``: each sample the largest force since the
    one before), the first sample in contact mode counts too: the plant steps it covers ran
    before the switch, under u2.  The 240 Hz samples alone miss most 1-2 ms impact spikes."""
    free = ~mode & ~released
    if "paddle_normal_force_peak" not in logs:
        force = logs["paddle_normal_force"][:, free]
    else:
        covers_free = free.copy()
        covers_free[1:] |= free[:-1] & ~released[1:]
        force = logs["paddle_normal_force_peak"][:, covers_free]
    return float(force.max()) if force.size else 0.0


def _longest_run(flags) -> int:
    """Length of the longest run of True in a boolean array."""
    best = run = 0
    for flag in flags:
        run = run + 1 if flag else 0
        best = max(best, run)
    return best


TAKEN_TOLERANCE_M = 0.03
"""A take ends with the box's grip point this close to the taker's hand [m], ..."""
HOME_TOLERANCE_M = 0.02
"""... and each paddle this close to where it started (home) [m]."""


def take_metrics(t, logs, pull_direction, grip_point) -> dict:
    """The take-away's figures (paper Fig. 4 h) from a run's logs: the taker's ``gripping``,
    ``pulling`` and ``hand_target``, the phase, the monitor's ``paddle_in_contact`` and
    ``paddle_force_on_box``, the box state and the paddle positions.  ``pull_direction`` (3) and
    ``grip_point`` (3, box frame) are the taker's.

    - ``taken``: at the end the taker grips the box, its grip point is within
      :data:`TAKEN_TOLERANCE_M` of the hand, no paddle touches it, and the paddles are home
      (within :data:`HOME_TOLERANCE_M` of where they started).
    - ``take_release_delay_s``: from the pull's onset to the last paddle leaving the box (the
      first sample from which neither paddle touches it again; None without a pull or a leave).
    - ``peak_resistance_n``: the largest component against the pull of the paddles' net force
      on the box, from the pull's onset to that leave (0 if it never pushes back).
    - ``released``: the robots let go of the presented box (a release was commanded).
    - ``false_release``: the release was commanded while the taker did not grip the box.
    - ``dropped``: the box was released and ended more than 5 cm below where it was, ungripped.
    """
    phase = logs["phase"][0]
    gripping = logs["gripping"][0] > 0.5
    pulling = np.flatnonzero(logs["pulling"][0] > 0.5)
    touching = (logs["paddle_in_contact"][0] > 0.5) | (logs["paddle_in_contact"][1] > 0.5)
    box = logs["box_state"]
    released = np.flatnonzero((phase >= Phase.RELEASE) & (phase <= Phase.RETREAT))
    first_release = released[0] if released.size else None
    still = np.flatnonzero(touching)
    left = still[-1] + 1 if still.size else 0  # no paddle touches from here to the end
    onset = pulling[0] if pulling.size else None
    delay = resistance = None
    if onset is not None:
        if left < len(t) and left >= onset:
            delay = float(t[left] - t[onset])
        u = np.asarray(pull_direction, dtype=float)
        u = u / np.linalg.norm(u)
        against = -(u @ logs["paddle_force_on_box"][:, onset:min(left, len(t) - 1) + 1])
        resistance = float(max(0.0, against.max())) if against.size else 0.0
    q, p = box[:4, -1] / np.linalg.norm(box[:4, -1]), box[4:7, -1]
    grip_world = p + _rotate(q, np.asarray(grip_point, dtype=float))
    paddles = logs["paddle_positions"]
    home = max(np.linalg.norm(paddles[:3, -1] - paddles[:3, 0]), np.linalg.norm(paddles[3:, -1] - paddles[3:, 0]))
    taken = bool(gripping[-1] and np.linalg.norm(grip_world - logs["hand_target"][:, -1]) <= TAKEN_TOLERANCE_M
                 and not touching[-1] and home <= HOME_TOLERANCE_M)
    false_release = bool(first_release is not None and not gripping[first_release])
    dropped = bool(first_release is not None and not gripping[-1]
                   and box[6, -1] < box[6, first_release] - 0.05)
    return {"taken": taken, "take_release_delay_s": delay, "peak_resistance_n": resistance,
            "released": first_release is not None, "false_release": false_release, "dropped": dropped}


def _rotate(q, v):
    """v rotated by the unit quaternion q = (w, x, y, z)."""
    w, x, y, z = q
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)
