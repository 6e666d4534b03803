"""Where a hand-over's time goes: the cost of every system in the diagram, each measured alone.

``handover-drake bench handover --breakdown`` runs the hand-over once and, at seeded random
ticks, takes a snapshot of every leaf system: a Context of that system alone, with the time,
state and parameters it has in the diagram and its input ports fixed to copies of the values
they receive there (:func:`snapshot`).  Each snapshot is that system at that instant, with its
logged inputs frozen.  After the run, each snapshot is stepped alone for one tick (the plant's
step) by a Simulator of that system only, and then every output port is evaluated once, as the
diagram's consumers would.  The wall time of that is the system's cost in that tick; the mean
and p95 over the samples go in the table, next to the whole diagram's wall time per tick and
the plant stepped alone.  Next to it, a second run times every Python system in place
(:mod:`~handover_drake.evaluation.in_place`): what it costs inside the running diagram, where
the caches are cold, which alone and hot it does not show.

What a row means: "µs per tick" is events + outputs of one system over one tick of the plant.
Drake evaluates outputs on demand, so some systems are computed in fewer ticks than the plant
takes: the contact branch only while the outer switch reads it, and the systems that only the
240 Hz samplers and loggers read (paddle positions, the contact monitor) only in ticks with a
motion-capture sample.  The ``computed in`` column gives that share, and ``average`` = cost x
share.  Every row includes the same overhead of a Simulator step and of Python's call into
Drake, measured on a system that does nothing (``idle_system_us``).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import time

import numpy as np
from pydrake.systems.analysis import InitializeParams, Simulator
from pydrake.systems.framework import Diagram, LeafSystem
from pydrake.multibody.plant import MultibodyPlant
from pydrake.geometry import SceneGraph

from handover_drake.leaf_system import LeafSystem as CachedWitnessLeafSystem


@dataclasses.dataclass
class SystemCost:
    """One row of the breakdown."""

    path: str
    """The system's path in the diagram, e.g. ``::handover::free_space::centralized_ik``."""
    kind: str
    """``python`` for a LeafSystem written in Python, else ``c++``."""
    mean_us: float
    """Mean wall time of one tick when the system is computed (events + every output once) [µs]."""
    p95_us: float
    """95th percentile of the same [µs]."""
    active_fraction: float
    """Fraction of the sampled ticks in which the diagram computes the system (1 unless it sits
    in a branch that a switch can leave unevaluated)."""
    average_us: float
    """``mean_us * active_fraction``: what the system costs the diagram per tick, on average [µs]."""
    samples: int
    in_place_us: float | None = None
    """Wall time per tick of the system's own Python inside the running diagram, the Drake calls
    it makes included (:mod:`~handover_drake.evaluation.in_place`); None for a C++ system."""


def leaf_systems(diagram: Diagram, skip=(MultibodyPlant, SceneGraph)) -> list:
    """Every leaf system of ``diagram``, sub-diagrams included, except the ``skip`` types."""
    found = []
    for system in diagram.GetSystems():
        if isinstance(system, Diagram):
            found.extend(leaf_systems(system, skip))
        elif not isinstance(system, skip):
            found.append(system)
    return found


def _is_python(system) -> bool:
    # Python subclasses of LeafSystem have a Python class defined outside pydrake.
    return isinstance(system, LeafSystem) and not type(system).__module__.startswith("pydrake")


def snapshot(system, diagram_context):
    """A root Context of ``system`` equal to its subcontext in ``diagram_context``, inputs fixed."""
    subcontext = system.GetMyContextFromRoot(diagram_context)
    context = system.CreateDefaultContext()
    context.SetTimeStateAndParametersFrom(subcontext)
    for i in range(system.num_input_ports()):
        port = system.get_input_port(i)
        if port.HasValue(subcontext):
            port.FixValue(context, port.EvalAbstract(subcontext).Clone())
    return context


def time_one_tick(system, context, tick: float) -> float:
    """Wall time [s] to step ``system`` alone from ``context`` by ``tick`` and evaluate its outputs.

    ``context`` must be a root Context of ``system`` (a :func:`snapshot`); it is consumed.
    """
    simulator = Simulator(system, context)
    simulator.Initialize(InitializeParams(suppress_initialization_events=True))
    t0 = context.get_time()
    outputs = [system.get_output_port(i) for i in range(system.num_output_ports())]
    start = time.perf_counter()
    simulator.AdvanceTo(t0 + tick)
    for port in outputs:
        port.Eval(simulator.get_context())
    return time.perf_counter() - start


class _Idle(CachedWitnessLeafSystem):
    """A system with one periodic event that does nothing: the floor of every row."""

    def __init__(self, period: float):
        super().__init__()
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, lambda context, state: None)
        self.DeclareDiscreteState(1)


def breakdown(diagram: Diagram, duration: float, samples: int, tick: float, *, seed: int = 0,
              active=None, progress=None) -> tuple[list[SystemCost], float, dict]:
    """Run ``diagram`` for ``duration`` s and take ``samples`` snapshots of every leaf.

    The snapshot times are drawn (seeded) on the grid of ``tick``, one in each of ``samples``
    equal intervals, so systems that tick slower than the plant are sampled at their true
    share of ticks.  ``active`` maps a path prefix to ``f(diagram_context) -> bool``: whether the
    diagram evaluates the systems under that prefix at that instant.  Returns (rows, most
    expensive first; the diagram's wall time per tick [µs]; the idle-system floor).
    ``progress(t)`` is called as the run advances.
    """
    leaves = leaf_systems(diagram)
    active = active or {}
    rng = np.random.default_rng(seed)
    steps = int(round(duration / tick))
    edges = np.linspace(0, steps, samples + 1).astype(int)
    times = [tick * int(rng.integers(a, b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]
    simulator = Simulator(diagram)
    simulator.Initialize()
    root = simulator.get_context()
    snapshots = {system: [] for system in leaves}
    used = {system: [] for system in leaves}
    wall = 0.0
    for t in times + [duration]:
        start = time.perf_counter()
        simulator.AdvanceTo(t)
        wall += time.perf_counter() - start
        if t == duration:
            break
        flags = {prefix: bool(test(root)) for prefix, test in active.items()}
        for system in leaves:
            path = system.GetSystemPathname()
            needed = all(flag for prefix, flag in flags.items() if path == prefix or path.startswith(prefix + "::"))
            used[system].append(needed)
            if needed:
                snapshots[system].append(snapshot(system, root))
        if progress is not None:
            progress(t)
    diagram_us = wall / steps * 1e6
    rows = []
    for system in leaves:
        costs = [time_one_tick(system, context, tick) * 1e6 for context in snapshots[system]]
        fraction = float(np.mean(used[system]))
        mean = float(np.mean(costs)) if costs else 0.0
        rows.append(SystemCost(system.GetSystemPathname(), "python" if _is_python(system) else "c++", mean,
                               float(np.percentile(costs, 95)) if costs else 0.0, fraction, mean * fraction,
                               len(costs)))
    rows.sort(key=lambda row: -row.average_us)
    idle = _Idle(tick)
    idle_costs = [time_one_tick(idle, idle.CreateDefaultContext(), tick) * 1e6 for _ in range(200)]
    return rows, diagram_us, {"idle_system_us": statistics.median(idle_costs)}


def bench_handover_breakdown(quick: bool = False) -> dict:
    """``handover-drake bench handover --breakdown``: µs per tick of every system of the default
    hand-over, each alone on its logged inputs, next to the diagram's total per tick and the
    plant stepped alone."""
    from handover_drake.evaluation.benchmarks import plant_only_wall_per_sim_s
    from handover_drake.handover.builder import build_handover
    from handover_drake.handover.scenario import load_handover

    scenario = load_handover()
    duration = 4.0 if quick else scenario.duration
    scenario = dataclasses.replace(scenario, duration=duration)
    built = build_handover(scenario)
    tick = scenario.scene.time_step
    mode = built.systems["selector"].GetOutputPort("mode")
    release = built.systems["supervisor"].GetOutputPort("release_command")

    def contact_branch_used(root) -> bool:
        # The hand-over's outer switch reads u1 in contact mode, and u1 until the release command.
        return mode.Eval(mode.get_system().GetMyContextFromRoot(root))[0] >= 0.5 and \
            release.Eval(release.get_system().GetMyContextFromRoot(root))[0] < 0.5

    rate = scenario.mocap.rate

    def mocap_tick(root) -> bool:
        # Systems read only by the 240 Hz samplers and loggers are computed in the ticks that
        # hold a motion-capture sample, not every tick.
        t = root.get_time()
        return math.floor((t + tick) * rate - 1e-9) >= math.ceil(t * rate - 1e-9)

    active = {built.systems["contact"].GetSystemPathname(): contact_branch_used,
              built.systems["paddles"].GetSystemPathname(): mocap_tick,
              built.systems["monitor"].GetSystemPathname(): mocap_tick}
    # A switch's port index is recomputed only when its mode input may have changed: the
    # selector's and the supervisor's states move at the motion capture's rate.
    for name in ("switch", "release_switch"):
        active[built.systems[name].GetSystemPathname() + "::mode_to_port_index"] = mocap_tick
    rows, diagram_us, extra = breakdown(built.diagram, duration, 100 if quick else 400, tick, active=active)
    in_place = in_place_us_per_tick(lambda: build_handover(scenario).diagram, duration, tick)
    for row in rows:
        row.in_place_us = in_place.get(row.path)
    plant_us = plant_only_wall_per_sim_s(scenario, duration) * tick * 1e6
    python_in_place = float(sum(in_place.values()))
    figures = {
        "diagram_us_per_tick": diagram_us,
        "plant_only_us_per_tick": plant_us,
        "systems_sum_us_per_tick": float(sum(row.average_us for row in rows)),
        "in_place_python_us_per_tick": python_in_place,
        "in_place_rest_us_per_tick": diagram_us - python_in_place,
        **extra,
        "rows": [dataclasses.asdict(row) for row in rows],
    }
    return figures


def in_place_us_per_tick(make_diagram, duration: float, tick: float) -> dict:
    """``{path: µs per tick}`` of every Python leaf system of ``make_diagram()``, timed in place
    (:class:`~handover_drake.evaluation.in_place.InPlaceTimer`) over ``duration`` s."""
    from handover_drake.evaluation.in_place import InPlaceTimer

    with InPlaceTimer() as timer:
        diagram = make_diagram()
        simulator = Simulator(diagram)
        simulator.Initialize()
        timer.reset()
        simulator.AdvanceTo(duration)
        python = [system for system in leaf_systems(diagram) if _is_python(system)]
        costs = timer.costs(python)
    steps = duration / tick
    return {system.GetSystemPathname(): seconds / steps * 1e6 for system, (seconds, _) in costs.items()}


def format_breakdown(figures: dict) -> str:
    """The breakdown as a markdown table (what ``bench handover --breakdown`` prints)."""
    in_place = "in_place_python_us_per_tick" in figures
    lines = ["| system | kind | µs per tick (mean / p95, when computed) | computed in | µs per tick, average |"
             + (" in place, µs per tick |" if in_place else ""),
             "|---|---|---|---|---|" + ("---|" if in_place else "")]

    def place(value) -> str:
        return "" if not in_place else (" – |" if value is None else f" {value:.1f} |")

    for row in figures["rows"]:
        lines.append(f"| `{row['path'].removeprefix('::handover::')}` | {row['kind']} | "
                     f"{row['mean_us']:.1f} / {row['p95_us']:.1f} | {100 * row['active_fraction']:.0f} % | "
                     f"{row['average_us']:.1f} |" + place(row.get("in_place_us")))
    lines.append(f"| **sum of the systems** | | | | **{figures['systems_sum_us_per_tick']:.0f}** |"
                 + (f" **{figures['in_place_python_us_per_tick']:.0f}** (Python) |" if in_place else ""))
    if in_place:
        lines.append(f"| the rest: plant, C++ systems, framework | | | | | {figures['in_place_rest_us_per_tick']:.0f} |")
    lines.append(f"| plant stepped alone (zero torques) | c++ | | | {figures['plant_only_us_per_tick']:.0f} |"
                 + place(None))
    lines.append(f"| **the whole diagram** | | | | **{figures['diagram_us_per_tick']:.0f}** |"
                 + (f" **{figures['diagram_us_per_tick']:.0f}** |" if in_place else ""))
    lines.append(f"\nEach row includes a Simulator step's overhead, {figures['idle_system_us']:.1f} µs on a system that "
                 "does nothing; one tick is one plant step (1 ms)."
                 + (" \"In place\" is each Python system's own wall time inside the running diagram, the "
                    "Drake calls it makes included and the Python systems it reads from excluded." if in_place else ""))
    return "\n".join(lines)
