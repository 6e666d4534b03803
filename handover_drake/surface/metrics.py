"""The figures of one surface-contact run (paper Fig. 1), from its logs (:func:`surface_metrics`)."""

from __future__ import annotations

import numpy as np

from handover_drake.surface.surface_task_planner import SurfacePhase

IMPACT_WINDOW_S = 0.3
"""The make's transient: the peak force is taken over this long from the first touch [s]."""


def surface_metrics(t, logs, scenario) -> dict:
    """The run's figures, judged against Drake's contact results (the monitor's ``contact``,
    logged at every plant step):

    - ``make_delay_s``: from the pad's first touch of the table to the first switch to contact
      (negative: before the touch);
    - ``break_delay_s``: from the pad's last leaving the table to the switch back to free;
    - ``peak_impact_force_n``: the largest normal force within ``IMPACT_WINDOW_S`` of the touch;
      ``impact_ratio``: it over the commanded ``task.normal_force``;
    - ``wipe_force_mean_n``, ``wipe_force_rms_error_n``: the normal force through the wipe, and
      its RMS difference from the command;
    - ``wipe_length_m``: how far the pad travelled along the surface in the wipe;
    - ``false_contact_s``: time in contact mode with the pad face truly more than the
      criterion's delta above the table, before the lift began (UNLOAD; after it, the
      confirmation is ``break_delay_s``); ``early_contact_s``: in contact mode before the
      first touch, within delta;
    - ``switches``: mode changes; ``success``: one switch each way, no false contact, the wipe
      at least 90 % of its length and the pad lifted off.
    """
    dt = float(np.median(np.diff(t)))
    mode = logs["mode"][0] >= 0.5
    phase = logs["phase"][0]
    touching = logs["contact"][0] > 0.5
    force = logs["contact"][1]
    changes = np.flatnonzero(mode[1:] != mode[:-1]) + 1
    to_contact = [k for k in changes if mode[k]]
    to_free = [k for k in changes if not mode[k]]
    touches = np.flatnonzero(touching)
    make = float(t[to_contact[0]] - t[touches[0]]) if to_contact and touches.size else None
    breaks = None
    if to_free and touches.size:
        left = touches[-1] + 1
        breaks = float(t[to_free[-1]] - t[min(left, len(t) - 1)])
    peak = None
    if touches.size:
        window = (t >= t[touches[0]]) & (t <= t[touches[0]] + IMPACT_WINDOW_S)
        peak = float(force[window].max())
    wiping = phase == SurfacePhase.WIPE
    wipe_mean = wipe_error = wipe_length = None
    if np.any(wiping):
        command = logs["normal_force_command"][0, wiping]
        wipe_mean = float(force[wiping].mean())
        wipe_error = float(np.sqrt(np.mean((force[wiping] - command) ** 2)))
        pad = logs["pad_position"][:, wiping]
        direction = np.asarray(scenario.task.wipe_direction, dtype=float)
        direction /= np.linalg.norm(direction)
        wipe_length = float(direction @ (pad[:, -1] - pad[:, 0]))
    # False contact: contact mode with the pad truly farther than delta from the table (a pad
    # within delta is in contact by the criterion's definition, touching or not).
    table = scenario.scene.table_pose.to_rigid_transform()
    gap = (table.inverse().rotation().matrix() @ (logs["pad_position"] - table.translation()[:, None]))[2]
    before_lift = phase < SurfacePhase.UNLOAD
    false_contact = float(np.count_nonzero(mode & (gap > scenario.estimator.contact_distance) & before_lift) * dt)
    lifted = bool(np.any(phase == SurfacePhase.LIFT)) and not touching[-1]
    task = scenario.task
    success = (len(to_contact) == 1 and len(to_free) == 1 and false_contact == 0.0 and lifted
               and wipe_length is not None and wipe_length >= 0.9 * task.wipe_length)
    return {
        "success": bool(success),
        "make_delay_s": make,
        "break_delay_s": breaks,
        "peak_impact_force_n": peak,
        "impact_ratio": None if peak is None else peak / task.normal_force,
        "wipe_force_mean_n": wipe_mean,
        "wipe_force_rms_error_n": wipe_error,
        "wipe_length_m": wipe_length,
        "false_contact_s": false_contact,
        "early_contact_s": float(np.count_nonzero(mode[:touches[0]]) * dt) if touches.size else 0.0,
        "switches": int(len(changes)),
        "lifted": lifted,
    }
