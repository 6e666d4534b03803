"""Test-wide settings (no network beyond a local Meshcat, a headless matplotlib) and what several
test files share (``from conftest import contact_truth``): the brute-force contact truth and a
motion capture without dropouts."""

import os

import numpy as np

os.environ.setdefault("DRAKE_ALLOW_NETWORK", "meshcat")
os.environ.setdefault("MPLBACKEND", "Agg")


def contact_truth(plant, plant_context, box_index, paddle_indices) -> list:
    """Brute force from the plant's contact results: [touching (2), normal force on the box (2)
    [N], support (1: the box touches something that is not a paddle), the supports' normal force
    on the box (1) [N], the paddles' net force on the box (3) [N]]."""
    results = plant.get_contact_results_output_port().Eval(plant_context)
    summary = [0.0] * 9
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        bodies = {info.bodyA_index(), info.bodyB_index()}
        if box_index not in bodies:
            continue
        for k, paddle in enumerate(paddle_indices):
            if paddle in bodies:
                summary[k] = 1.0
                summary[2 + k] += abs(info.contact_force() @ info.point_pair().nhat_BA_W)
                on_box = info.contact_force() if info.bodyB_index() == box_index else -info.contact_force()
                summary[6:9] = (np.array(summary[6:9]) + on_box).tolist()
                break
        else:
            summary[4] = 1.0
            summary[5] += abs(info.contact_force() @ info.point_pair().nhat_BA_W)
    return summary


def mocap_without_dropouts(**fields):
    """A MocapConfig with the dropouts off unless ``fields`` turn them on (its other defaults
    kept): a sensor test turns on only the imperfection it checks."""
    from handover_drake.sensing.config import MocapConfig

    return MocapConfig(**{"dropout_probability": 0.0, "occluded_dropout_probability": 0.0, **fields})


def run_planner_with_ideal_arms(planner, config, box_path, duration):
    """Drive a VirtualObjectPlanner by hand with ideal arms: the box from ``box_path(t) ->
    (position, velocity)`` (upright; each sample one measurement period old, as the motion
    capture's sampler shows it when read at its own instants), the end-effectors placed where
    the planner commanded them at the previous tick, its measurement and tick at ``config``'s
    periods in the order of its one event (the measurement, then the tick).  Returns per tick:
    t, box position, commanded paddle positions (N, 2, 3) and velocities, the approach state."""
    step = config.planner_period
    context = planner.CreateDefaultContext()
    ee_p = np.array([0.55, 0.30, 0.45, 0.55, -0.30, 0.45])
    ee_v, ee_a = np.zeros(6), np.zeros(6)
    meas_period = config.measurement_period
    out = dict(t=[], box=[], paddle=[], paddle_velocity=[], approach=[])
    next_measure = 0.0
    for k in range(int(round(duration / step))):
        t = k * step
        context.SetTime(t)
        box_p, _ = box_path(t)
        sample, _ = box_path(max(0.0, t - meas_period))
        planner.GetInputPort("box_pose_measured").FixValue(context, np.concatenate([[1.0, 0.0, 0.0, 0.0], sample]))
        planner.GetInputPort("end_effector_position").FixValue(context, ee_p)
        planner.GetInputPort("end_effector_velocity").FixValue(context, ee_v)
        planner.GetInputPort("end_effector_acceleration").FixValue(context, ee_a)
        state = context.get_discrete_state().Clone()
        if t >= next_measure - 1e-12:
            planner._measure(context, state)
            context.SetDiscreteState(state)
            state = context.get_discrete_state().Clone()
            next_measure += meas_period
        planner._tick(context, state)
        context.SetDiscreteState(state)
        ee_p = planner.GetOutputPort("grasp_position_desired").Eval(context).copy()
        v = planner.GetOutputPort("grasp_velocity_desired").Eval(context)
        a = planner.GetOutputPort("grasp_acceleration_desired").Eval(context)
        ee_v, ee_a = np.concatenate([v[3:6], v[9:12]]), np.concatenate([a[3:6], a[9:12]])
        out["t"].append(t)
        out["box"].append(box_p)
        out["paddle"].append(ee_p.reshape(2, 3))
        out["paddle_velocity"].append(ee_v.reshape(2, 3))
        out["approach"].append(planner.GetOutputPort("approach_state").Eval(context).copy())
    return {name: np.array(values) for name, values in out.items()}
