"""``handover-drake bench control-loop``: the hardware controller's tick against its 1 kHz deadline.

The controller diagram alone (:func:`~handover_drake.hardware.controller.build_controller`, as
``handover-drake control`` runs it) is fed a recorded session: every message the simulated
station sent during an LCM-loopback hand-over (arm status at 1 kHz, OptiTrack frames at 240 Hz,
in the order and at the simulated times they were sent), replayed at 1 kHz of wall time, as
:class:`~handover_drake.hardware.status_paced_loop.StatusPacedLoop` runs the controller.  A
tick is one status period: the status (and whatever came with it) is published on the
controller's bus and its Simulator advances to the tick's time, which handles it and publishes
the command; then the frames sent before the next status are published and the work the next
status cannot change runs (:func:`~handover_drake.hardware.status_paced_loop.advance_between_ticks`:
the pending updates and the 240 Hz events), before the next status is due.  The tick's time is
the wall time from the status's due time to the return of its advance (the command is published
inside it): what a robot waits for between sending its status and getting its command.  A cycle
(tick and work between ticks) longer than a period delays the next status's tick, and that wait
counts in the next tick's time, as on a real loop.

Figures (µs): ``tick_us_p50``, ``tick_us_p99``, ``tick_us_p999``, ``tick_us_max``, the counts
``ticks_over_1ms``, ``ticks_over_2ms`` and ``ticks``; the same with ``contact_`` for the ticks
in which the controller's mode is contact (u1 holds the box), with ``between_`` for the work
between ticks and ``cycle_`` for the two together, and with ``take_`` for the take-away
(``diagrams/handover_take.yaml``).  The replayed commands are also compared with those
the controller sent in the recorded session (``command_max_difference``): the same inputs at
the same times must give the same commands.  Python's garbage collections during the ticks are
counted with their longest pause (``gc_collections``, ``gc_full_collections``,
``gc_pause_us_max``): a full collection in the loop is unbounded work.
"""

from __future__ import annotations

import gc
import math
import time
import numpy as np
from drake import lcmt_iiwa_command
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from handover_drake.handover.scenario import HandoverScenario, load_handover
from handover_drake.hardware.config import LcmBoundaryConfig
from handover_drake.hardware.session_log import RecordedSession, SessionRecorder
from handover_drake.hardware.status_paced_loop import (advance_between_ticks, freeze_startup_objects,
                                                       loop_figures, release_startup_objects, tick_figures)
from handover_drake.paths import DIAGRAMS_DIR
from handover_drake.progress import Progress

def record_session(scenario: HandoverScenario, config: LcmBoundaryConfig | None = None,
                   show_progress: bool = False, path=None) -> RecordedSession:
    """Run the LCM loopback of ``scenario`` and keep every message on the bus, stamped with the
    simulated time at which it was delivered (:class:`SessionRecorder`; ``path``: also an LCM log)."""
    from handover_drake.handover.builder import advance_in_steps
    from handover_drake.hardware.loopback import build_loopback

    config = config or LcmBoundaryConfig()
    lcm = DrakeLcm("memq://")
    parent, _, _, _ = build_loopback(scenario, config, lcm=lcm)
    simulator = Simulator(parent)
    recorder = SessionRecorder(lcm, lambda: simulator.get_context().get_time(), config, path)
    advance_in_steps(simulator, scenario.duration, "record session", show_progress)
    lcm.HandleSubscriptions(0)  # what the last step sent
    session = recorder.close()
    session.duration = float(scenario.duration)
    return session


def replay_ticks(scenario: HandoverScenario, session: RecordedSession, config: LcmBoundaryConfig | None = None,
                 paced: bool = True, show_progress: bool = False) -> dict:
    """Feed ``session`` to a fresh controller, one status period per tick, as
    :class:`~handover_drake.hardware.status_paced_loop.StatusPacedLoop` runs it (a tick, then
    the work between ticks); returns the per-tick wall times [µs] (``ticks``), those of the work
    between ticks (``between``), whether each tick was in contact mode (``contact``) and the
    replayed commands by channel (``commands``).  ``paced``: each status is due at its time
    after the first (1 kHz of wall time) and its tick is timed from then, so a status that waits
    for the previous cycle counts its wait; else as fast as it runs."""
    from handover_drake.hardware.controller import build_controller

    config = config or LcmBoundaryConfig()
    lcm = DrakeLcm("memq://")
    controller = build_controller(scenario, lcm, config)
    simulator = Simulator(controller.diagram)
    context = simulator.get_mutable_context()
    mode = controller.diagram.GetOutputPort("mode")
    replayed = {channel: [] for channel in session.commands}
    for channel in replayed:
        lcm.Subscribe(channel, lambda data, c=channel: replayed[c].append(bytes(data)))
    period = config.status_period
    count = int(math.floor(session.duration / period + 1e-9))
    ticks, between, contact = np.empty(count), np.empty(count), np.zeros(count, dtype=bool)
    messages, next_message = session.station, 0
    simulator.Initialize()
    freeze_startup_objects()  # as StatusPacedLoop does
    bar = Progress(total=count, label="control loop", unit="ticks", quiet=not show_progress)
    collections = []  # (generation, wall time [µs]) of each garbage collection during the ticks
    began = {}

    def watch(phase, info):
        if phase == "start":
            began["t"] = time.perf_counter()
        else:
            collections.append((info["generation"], (time.perf_counter() - began.pop("t")) * 1e6))

    def deliver(index, until):
        """Publish the session's messages from ``index`` on with times up to ``until``."""
        while index < len(messages) and messages[index][0] <= until:
            lcm.Publish(messages[index][1], messages[index][2])
            index += 1
        return index

    gc.callbacks.append(watch)
    try:
        start = time.perf_counter()
        for k in range(count):
            t = (k + 1) * period
            arrival = start + k * period  # when the status is due (paced)
            if paced:
                while time.perf_counter() < arrival:
                    pass  # spin: a sleep's wake-up jitter is as large as the deadline
            begin = arrival if paced else time.perf_counter()  # a status that waited for the loop counts its wait
            next_message = deliver(next_message, t - period + 1e-9)  # the status, and what came with it
            simulator.AdvanceTo(t)
            done = time.perf_counter()
            ticks[k] = (done - begin) * 1e6
            contact[k] = mode.Eval(context)[0] >= 0.5
            next_message = deliver(next_message, t - 1e-9)  # frames sent between this status and the next
            advance_between_ticks(simulator, (k + 2) * period)  # the next tick's time, computed as it will be
            between[k] = (time.perf_counter() - done) * 1e6
            if k % 100 == 99:
                bar.update(k + 1)
    finally:
        gc.callbacks.remove(watch)
        release_startup_objects()
    bar.close()
    lcm.HandleSubscriptions(0)  # the last tick's commands
    return {"ticks": ticks, "between": between, "contact": contact, "commands": replayed,
            "collections": collections}


def channel_differences(recorded: dict, replayed: dict) -> dict:
    """Per command channel, the largest torque difference [N m] between the recorded and the
    replayed commands, matched in order (inf if their counts differ)."""
    differences = {}
    for channel, messages in recorded.items():
        again = replayed.get(channel, [])
        worst = 0.0 if len(again) == len(messages) else math.inf
        for a, b in zip(messages, again) if math.isfinite(worst) else ():
            ta = np.asarray(lcmt_iiwa_command.decode(a).joint_torque)
            tb = np.asarray(lcmt_iiwa_command.decode(b).joint_torque)
            worst = max(worst, float(np.max(np.abs(ta - tb))) if ta.size else 0.0)
        differences[channel] = worst
    return differences


def command_difference(recorded: dict, replayed: dict) -> float:
    """The largest of :func:`channel_differences` (0 without channels)."""
    return max(channel_differences(recorded, replayed).values(), default=0.0)


def bench_scenario(scenario: HandoverScenario, prefix: str = "", paced: bool = True,
                   show_progress: bool = False) -> dict:
    """Record ``scenario``'s loopback session, replay it to a fresh controller, and return the
    tick figures (all ticks, and ``contact_`` ones) and ``command_max_difference``."""
    session = record_session(scenario, show_progress=show_progress)
    run = replay_ticks(scenario, session, paced=paced, show_progress=show_progress)
    figures = loop_figures(run["ticks"], run["between"], prefix)
    figures.update(tick_figures(run["ticks"][run["contact"]], f"{prefix}contact_"))
    figures[f"{prefix}command_max_difference"] = command_difference(session.commands, run["commands"])
    pauses = [us for _, us in run["collections"]]
    figures[f"{prefix}gc_collections"] = len(pauses)
    figures[f"{prefix}gc_full_collections"] = sum(1 for generation, _ in run["collections"] if generation == 2)
    figures[f"{prefix}gc_pause_us_max"] = max(pauses, default=0.0)
    return figures


def bench_control_loop(quick: bool = False) -> dict:
    """The default hand-over and the take-away (quick: the first 2 s of the hand-over only)."""
    import dataclasses

    handover = load_handover()
    if quick:
        return bench_scenario(dataclasses.replace(handover, duration=2.0))
    figures = bench_scenario(handover)
    figures.update(bench_scenario(load_handover(DIAGRAMS_DIR / "handover_take.yaml"), prefix="take_"))
    return figures
