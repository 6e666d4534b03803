"""``handover-drake bench control-loop``: the hardware controller's tick against its 1 kHz deadline.

The controller diagram alone (:func:`~handover_drake.hardware.controller.build_controller`, as
``handover-drake control`` runs it) is fed a recorded session: every message the simulated
station sent during an LCM-loopback hand-over (arm status at 1 kHz, OptiTrack frames at 240 Hz,
in the order and at the simulated times they were sent), replayed at 1 kHz of wall time.  A
tick is one status period: the messages of that millisecond are published on the controller's
bus and its Simulator advances to the tick's time, which handles them, runs the controller's
updates and publishes its command.  The tick's time is the wall time from the status message's
publication to the return of that advance (the command is published inside it): what a robot
waits for between sending its status and getting its command.  A tick that ends past its
deadline delays the next (it is not skipped), as a real loop would.

Figures (µs): ``tick_us_p50``, ``tick_us_p99``, ``tick_us_p999``, ``tick_us_max``, the counts
``ticks_over_1ms``, ``ticks_over_2ms`` and ``ticks``; the same with ``contact_`` for the ticks
in which the controller's mode is contact (u1 holds the box), and with ``take_`` for the
take-away (``diagrams/handover_take.yaml``).  The replayed commands are also compared with those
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
from handover_drake.paths import DIAGRAMS_DIR
from handover_drake.progress import Progress

DEADLINE_US = 1000.0
"""The iiwa FRI period: a command is due 1 ms after the status [µs]."""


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
    """Feed ``session`` to a fresh controller, one status period per tick; returns the per-tick
    wall times [µs] (``ticks``), whether each tick was in contact mode (``contact``) and the
    replayed commands by channel (``commands``).  ``paced``: each tick starts no earlier than
    its time after the first (1 kHz of wall time); else as fast as it runs."""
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
    ticks, contact = np.empty(count), np.zeros(count, dtype=bool)
    messages, next_message = session.station, 0
    simulator.Initialize()
    bar = Progress(total=count, label="control loop", unit="ticks", quiet=not show_progress)
    collections = []  # (generation, wall time [µs]) of each garbage collection during the ticks
    began = {}

    def watch(phase, info):
        if phase == "start":
            began["t"] = time.perf_counter()
        else:
            collections.append((info["generation"], (time.perf_counter() - began.pop("t")) * 1e6))

    gc.callbacks.append(watch)
    start = time.perf_counter()
    for k in range(count):
        t = (k + 1) * period
        if paced:
            while time.perf_counter() - start < k * period:
                pass  # spin: a sleep's wake-up jitter is as large as the deadline
        begin = time.perf_counter()
        while next_message < len(messages) and messages[next_message][0] <= t - period + 1e-9:
            lcm.Publish(messages[next_message][1], messages[next_message][2])
            next_message += 1
        simulator.AdvanceTo(t)
        ticks[k] = (time.perf_counter() - begin) * 1e6
        contact[k] = mode.Eval(context)[0] >= 0.5
        if k % 100 == 99:
            bar.update(k + 1)
    gc.callbacks.remove(watch)
    bar.close()
    lcm.HandleSubscriptions(0)  # the last tick's commands
    return {"ticks": ticks, "contact": contact, "commands": replayed, "collections": collections}


def tick_figures(ticks_us, prefix: str = "") -> dict:
    """Percentiles and deadline counts of per-tick wall times [µs]."""
    ticks_us = np.asarray(ticks_us, dtype=float)
    if ticks_us.size == 0:
        return {f"{prefix}ticks": 0}
    p50, p99, p999 = np.percentile(ticks_us, [50, 99, 99.9])
    return {f"{prefix}tick_us_p50": float(p50), f"{prefix}tick_us_p99": float(p99),
            f"{prefix}tick_us_p999": float(p999), f"{prefix}tick_us_max": float(ticks_us.max()),
            f"{prefix}ticks_over_1ms": int(np.count_nonzero(ticks_us > DEADLINE_US)),
            f"{prefix}ticks_over_2ms": int(np.count_nonzero(ticks_us > 2 * DEADLINE_US)),
            f"{prefix}ticks": int(ticks_us.size)}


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
    figures = tick_figures(run["ticks"], prefix)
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
