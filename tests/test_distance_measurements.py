"""The estimator's distance as a component: point-to-plane and point-to-geometry signed distances
(``criterion/point_to_geometry_distance.py``) held to Drake's geometry queries, and their reading
in the statistics (``noise_model="signed"``) held to scipy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.geometry import Box, Cylinder, GeometryInstance, HalfSpace, ProximityProperties, SceneGraph, Sphere
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator
from scipy import stats as scipy_stats

from handover_drake.criterion import config as criterion_config
from handover_drake.criterion import stats
from handover_drake.criterion.contact_probability_estimator import ContactProbabilityEstimator
from handover_drake.criterion.point_to_geometry_distance import PointToGeometryDistance, Shape
from handover_drake.errors import InputError
from handover_drake.handover.scenario import load_handover

SHAPES = [Shape("box", (0.265, 0.365, 0.25)), Shape("cylinder", (0.05, 0.3)), Shape("sphere", (0.1,)),
          Shape("half_space")]


def _drake_shape(shape: Shape):
    return {"box": lambda: Box(*shape.size), "cylinder": lambda: Cylinder(*shape.size),
            "sphere": lambda: Sphere(*shape.size), "half_space": HalfSpace}[shape.kind]()


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.kind)
def test_signed_distance_equals_drakes_geometry_query(shape):
    """Points inside, outside and near edges and corners of a posed shape: the closed form
    equals ``QueryObject.ComputeSignedDistanceToPoint`` (inside negative)."""
    rng = np.random.default_rng(7)
    scene_graph = SceneGraph()
    source = scene_graph.RegisterSource("test")
    pose = RigidTransform(RollPitchYaw(*rng.uniform(-math.pi, math.pi, 3)), rng.uniform(-0.5, 0.5, 3))
    instance = GeometryInstance(pose, _drake_shape(shape), shape.kind)
    instance.set_proximity_properties(ProximityProperties())
    scene_graph.RegisterAnchoredGeometry(source, instance)
    query = scene_graph.get_query_output_port().Eval(scene_graph.CreateDefaultContext())
    scale = max(shape.size, default=0.2)
    points_G = rng.uniform(-1.5 * scale, 1.5 * scale, (300, 3))
    points_G[:40] = rng.uniform(-0.45, 0.45, (40, 3)) * min(shape.size, default=0.2)  # inside the solids
    system = PointToGeometryDistance(shape, 1, pose)
    inside = 0
    for p_G in points_G:
        p_W = pose.multiply(p_G)
        (drake,) = query.ComputeSignedDistanceToPoint(p_W, 100.0)
        ours = system.distance(p_W)
        assert ours == pytest.approx(drake.distance, abs=1e-12), (shape.kind, p_G)
        inside += ours < 0
    assert inside >= 40 if shape.size else inside >= 20  # the comparison covered the inside


def test_the_system_reads_a_measured_pose_as_a_known_one_and_reduces_its_points():
    shape = SHAPES[0]
    pose = RigidTransform(RollPitchYaw(0.1, -0.2, 0.7), [0.4, 0.1, 0.9])
    q = pose.rotation().ToQuaternion()
    pose_vector = np.array([q.w(), q.x(), q.y(), q.z(), *pose.translation()])
    points = np.concatenate([pose.multiply([0.0, 0.19, 0.0]), pose.multiply([0.0, -0.2, 0.01])])  # 7.5, 17.5 mm out
    known = PointToGeometryDistance(shape, 2, pose, reduce="all", offset=0.001)
    measured = PointToGeometryDistance(shape, 2, None, reduce="any")
    context = known.CreateDefaultContext()
    known.GetInputPort("points").FixValue(context, points)
    assert known.GetOutputPort("distance").Eval(context)[0] == pytest.approx(0.0175 - 0.001, abs=1e-12)
    context = measured.CreateDefaultContext()
    measured.GetInputPort("points").FixValue(context, points)
    pose_vector[:4] *= 2.0  # a measured quaternion off unit length
    measured.GetInputPort("geometry_pose").FixValue(context, pose_vector)
    assert measured.GetOutputPort("distance").Eval(context)[0] == pytest.approx(0.0075, abs=1e-12)
    points[4] = math.nan  # a lost marker: a missing sample
    measured.GetInputPort("points").FixValue(context, points)
    assert math.isnan(measured.GetOutputPort("distance").Eval(context)[0])


def test_bad_shapes_and_reductions_are_one_line_errors():
    with pytest.raises(ValueError, match=r"a cylinder takes 2 sizes > 0, got \(0.1,\)"):
        Shape("cylinder", (0.1,))
    with pytest.raises(ValueError, match="shape must be one of"):
        Shape("torus", (1.0, 0.1))
    with pytest.raises(ValueError, match="reduce must be one of"):
        PointToGeometryDistance(SHAPES[2], 2, reduce="mean")


# ---- the signed reading in the statistics -------------------------------------------------------

def _signed(mode="normal", **changes):
    return stats.CriterionParameters(1, 15, 0.004, 0.001, mode=mode, noise_model="signed", **changes)


@pytest.mark.parametrize("spread", stats.SPREADS)
def test_signed_normal_reading_is_the_normal_law_without_a_bias(spread):
    """P(D <= delta) = Phi((delta - mu)/s), s^2 = max(var, sigma^2) (/ n), and the separation
    probability its complement: a signed distance has no bias to remove."""
    p = _signed(spread=spread)
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(2, 16))
        mean, var = rng.uniform(0.0, 0.008), rng.uniform(0.0, 4e-6)
        s2 = max(var, p.noise_std**2) / (n if spread == "standard_error" else 1)
        contact, separation = stats.probabilities(n, mean, var, math.nan, p)
        assert contact == pytest.approx(scipy_stats.norm.cdf(p.contact_distance, mean, math.sqrt(s2)), abs=1e-14)
        assert separation == pytest.approx(1.0 - contact, abs=1e-14)


def test_signed_exact_reading_is_the_one_sided_z_test_and_has_its_size():
    """``exact``: Phi((delta - mu) sqrt(n) / sigma), scipy's; and a test of size alpha: with the
    true distance at delta, the confidence passes 1 - alpha in alpha of the windows."""
    p = _signed("exact")
    assert stats.probabilities(9, 0.005, math.nan, math.nan, p)[0] == pytest.approx(
        scipy_stats.norm.cdf(p.contact_distance, 0.005, p.noise_std / 3.0), abs=1e-15)
    rng = np.random.default_rng(11)
    windows = p.contact_distance + p.noise_std * rng.standard_normal((40000, p.window_size))
    contact, separation = stats.contact_probability_batch(windows, p)
    passed = np.mean(contact[:, -1] > 0.95)
    assert abs(passed - 0.05) < 4 * math.sqrt(0.05 * 0.95 / 40000)
    np.testing.assert_allclose(separation[:, -1], 1.0 - contact[:, -1], atol=1e-12)


def test_the_chi_reading_is_refused_for_a_signed_distance():
    with pytest.raises(ValueError, match="mode 'chi' does not apply to a signed distance"):
        _signed("chi")
    entry = criterion_config.ContactProbabilityEstimator(mode="chi",
                                                         measurement=criterion_config.PointToGeometryDistance())
    with pytest.raises(InputError, match=r"estimator.mode 'chi' does not apply to a signed distance "
                                         r"\(PointToGeometryDistance\): use 'normal' or 'exact'"):
        entry.validate()


@pytest.mark.parametrize("mode", ["normal", "exact"])
def test_an_estimator_on_a_distance_input_ticks_as_the_statistics_state(mode):
    """The estimator reading a measured distance (the compiled tick in ``normal``) gives, tick
    by tick, the batch statistics of the same stream, lost samples included."""
    p = _signed(mode)
    rng = np.random.default_rng(5)
    stream = 0.004 + 0.003 * np.sin(np.arange(300) / 30.0) + 0.001 * rng.standard_normal(300)
    stream[rng.random(300) < 0.1] = math.nan
    estimator = ContactProbabilityEstimator(p, 1.0 / 240.0, inputs="distance")
    simulator = Simulator(estimator)
    context = simulator.get_mutable_context()
    port = estimator.GetInputPort("distance")
    got = []
    for k, r in enumerate(stream):
        port.FixValue(context, [r])
        simulator.AdvanceTo((k + 0.5) / 240.0)  # past the tick at k / 240, which reads stream[k]
        got.append([estimator.GetOutputPort(name).Eval(context)[0]
                    for name in ("contact_probability", "separation_probability")])
    expected = np.column_stack(stats.contact_probability_batch(stream, p))
    np.testing.assert_allclose(np.asarray(got), expected, atol=1e-12)


def test_estimator_inputs_are_checked():
    with pytest.raises(ValueError, match="inputs must be one of"):
        ContactProbabilityEstimator(_signed(), 0.01, inputs="pose")


# ---- in a scenario ----------------------------------------------------------------------------

@pytest.mark.parametrize("text, expected", [
    ("!PointToGeometryDistance {shape: cylinder, size: [0.1]}", "estimator.measurement.size of a cylinder must be 2 values"),
    ("!PointToGeometryDistance {reduce: mean}", "estimator.measurement.reduce must be one of"),
    ("!PointToPlaneDistance {normal: [0, 0, 0]}", "estimator.measurement.normal must not be zero"),
])
def test_bad_measurements_in_a_scenario_name_their_field(tmp_path, text, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(f"estimator: {{measurement: {text}}}\n")
    with pytest.raises(InputError) as error:
        load_handover(path).validate()
    assert expected in str(error.value)


def test_the_hand_over_on_the_paddles_distance_to_the_box_surface(tmp_path):
    """``estimator.measurement: !PointToGeometryDistance {}``: the pads' signed distance to the
    box posed by the motion capture, delta the pad-to-face gap (4 mm).  The hand-over succeeds,
    the switch to contact comes within a motion-capture sample before to three after both pads
    touch (a gap within delta is contact by definition), never falsely."""
    path = tmp_path / "geometry.yaml"
    path.write_text("estimator: {contact_distance: 0.004, measurement: !PointToGeometryDistance {}}\n")
    from handover_drake.handover.builder import build_handover

    handover = build_handover(load_handover(path))
    assert "distance_measurement" in [s.get_name() for s in handover.diagram.GetSystems()]
    metrics = handover.run().metrics
    assert metrics["handed_over"] and not metrics["dropped"] and metrics["switches"] == 2
    assert metrics["false_contact_s"] == 0.0 and metrics["placed_error_m"] < 0.005
    assert -1.5 / 240 <= metrics["detection_delay_s"] <= 3.5 / 240
