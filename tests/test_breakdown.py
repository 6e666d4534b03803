"""The per-system breakdown (``bench handover --breakdown``): snapshots reproduce the diagram."""

import time

import numpy as np
import pytest
from pydrake.systems.analysis import InitializeParams, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from handover_drake import example_1d
from handover_drake.evaluation import breakdown as bd


def _built():
    return example_1d.build_example_1d(example_1d.load_example_1d())


def test_a_snapshot_stepped_alone_computes_what_the_diagram_computes():
    built = _built()
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    simulator.AdvanceTo(0.6)  # in the middle of the approach: the window is full and moving
    root = simulator.get_context()
    for system in (built.estimator, built.selector, built.system_sensor):
        alone = Simulator(system, bd.snapshot(system, root))
        alone.Initialize(InitializeParams(suppress_initialization_events=True))
        alone.AdvanceTo(0.6 + 1e-3)
        expected = Simulator(built.diagram, root.Clone())
        expected.Initialize(InitializeParams(suppress_initialization_events=True))
        expected.AdvanceTo(0.6 + 1e-3)
        in_diagram = system.GetMyContextFromRoot(expected.get_context())
        for group in range(system.num_discrete_state_groups()):
            got = alone.get_context().get_discrete_state(group).get_value()
            want = in_diagram.get_discrete_state(group).get_value()
            np.testing.assert_array_equal(got, want, err_msg=f"{system.get_name()} group {group}")


def test_a_snapshot_has_the_inputs_the_system_had():
    built = _built()
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    simulator.AdvanceTo(0.3)
    root = simulator.get_context()
    snap = bd.snapshot(built.estimator, root)
    for i in range(built.estimator.num_input_ports()):
        port = built.estimator.get_input_port(i)
        np.testing.assert_array_equal(port.Eval(snap), port.Eval(built.estimator.GetMyContextFromRoot(root)))


def test_breakdown_lists_every_leaf_and_honours_the_active_predicate():
    built = _built()
    leaves = bd.leaf_systems(built.diagram)
    selector_path = built.selector.GetSystemPathname()
    # The selector counts as computed only in the second half of the run.
    rows, diagram_us, extra = bd.breakdown(
        built.diagram, 0.4, 40, 1e-3, active={selector_path: lambda root: root.get_time() >= 0.2})
    assert sorted(row.path for row in rows) == sorted(s.GetSystemPathname() for s in leaves)
    by_path = {row.path: row for row in rows}
    selector = by_path[selector_path]
    assert selector.active_fraction == pytest.approx(0.5, abs=0.05)
    assert selector.samples == round(selector.active_fraction * 40)
    assert selector.average_us == pytest.approx(selector.mean_us * selector.active_fraction)
    assert all(row.active_fraction == 1.0 for row in rows if row.path != selector_path)
    assert all(row.mean_us > 0 and row.p95_us >= 0 for row in rows if row.samples)
    assert [row.average_us for row in rows] == sorted((row.average_us for row in rows), reverse=True)
    assert diagram_us > 0 and extra["idle_system_us"] > 0


def test_a_prefix_does_not_match_a_sibling_with_a_longer_name():
    # "::diagram::selector" must not switch off "::diagram::selector_extra" (the hand-over's
    # "contact" branch and its "contact_monitor" sibling).
    built = _built()
    estimator_path = built.estimator.GetSystemPathname()
    prefix = estimator_path[: -len("estimator")] + "est"
    rows, _, _ = bd.breakdown(built.diagram, 0.05, 5, 1e-3, active={prefix: lambda root: False})
    assert {row.path: row.active_fraction for row in rows}[estimator_path] == 1.0


def test_format_breakdown_has_a_row_per_system_and_the_totals():
    figures = {"rows": [{"path": "::handover::a", "kind": "python", "mean_us": 10.0, "p95_us": 12.0,
                         "active_fraction": 0.5, "average_us": 5.0, "samples": 3}],
               "systems_sum_us_per_tick": 5.0, "plant_only_us_per_tick": 200.0, "diagram_us_per_tick": 300.0,
               "idle_system_us": 3.0}
    text = bd.format_breakdown(figures)
    assert "| `a` | python | 10.0 / 12.0 | 50 % | 5.0 |" in text
    assert "300" in text and "200" in text


class _Spinner(LeafSystem):
    """Spins for a known time in its update every 10 ms (``update_s``) and in its output
    (``output_s``); with ``reads``, its update first evaluates its input (another system's
    output).  Milliseconds, so that a preemption on a loaded machine moves a figure by little."""

    def __init__(self, update_s=0.0, output_s=0.0, reads=False):
        super().__init__()
        self._update_s, self._output_s = update_s, output_s
        self._input = self.DeclareVectorInputPort("x", 1) if reads else None
        self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(1e-2, 0.0, self._update)
        self.DeclareVectorOutputPort("y", 1, self._output)

    @staticmethod
    def _spin(seconds):
        end = time.perf_counter() + seconds
        while time.perf_counter() < end:
            pass

    def _update(self, context, state):
        if self._input is not None:
            self._input.Eval(context)
        self._spin(self._update_s)

    def _output(self, context, output):
        self._spin(self._output_s)
        output.SetAtIndex(0, context.get_time())


def test_in_place_time_goes_to_the_system_that_spends_it():
    # The reader's update pulls the source's output (recomputed every tick: it depends on the
    # time), so an inclusive timer would give the reader >= 3 ms a tick; exclusive gives ~1 ms.
    def make():
        builder = DiagramBuilder()
        source = builder.AddNamedSystem("source", _Spinner(output_s=2e-3))
        reader = builder.AddNamedSystem("reader", _Spinner(update_s=1e-3, reads=True))
        builder.AddNamedSystem("idle", _Spinner())
        builder.Connect(source.get_output_port(), reader.get_input_port())
        return builder.Build()

    original = _Spinner._update
    costs = bd.in_place_us_per_tick(make, 0.5, 1e-2)
    by_name = {path.rsplit("::", 1)[-1]: us for path, us in costs.items()}
    assert set(by_name) == {"source", "reader", "idle"}
    # Each spins at least its own time, and a loaded machine only adds to each (no upper bound
    # in microseconds).  A reader timed inclusive of the source it pulls would show the source's
    # time plus its own 1 ms: at least source + 975 us.
    assert by_name["source"] >= 1950 and by_name["reader"] >= 975
    assert by_name["reader"] < by_name["source"] + 900, "the source's time must not be counted in its reader"
    assert by_name["idle"] < by_name["reader"] / 5
    assert _Spinner._update is original  # the classes are restored on exit


def test_format_breakdown_shows_the_in_place_column_when_measured():
    figures = {"rows": [{"path": "::handover::a", "kind": "python", "mean_us": 10.0, "p95_us": 12.0,
                         "active_fraction": 0.5, "average_us": 5.0, "samples": 3, "in_place_us": 7.5},
                        {"path": "::handover::b", "kind": "c++", "mean_us": 2.0, "p95_us": 3.0,
                         "active_fraction": 1.0, "average_us": 2.0, "samples": 3, "in_place_us": None}],
               "systems_sum_us_per_tick": 7.0, "plant_only_us_per_tick": 200.0, "diagram_us_per_tick": 300.0,
               "idle_system_us": 3.0, "in_place_python_us_per_tick": 7.5, "in_place_rest_us_per_tick": 292.5}
    text = bd.format_breakdown(figures)
    assert "| `a` | python | 10.0 / 12.0 | 50 % | 5.0 | 7.5 |" in text
    assert "| `b` | c++ | 2.0 / 3.0 | 100 % | 2.0 | – |" in text
    assert "| the rest: plant, C++ systems, framework | | | | | 292 |" in text
