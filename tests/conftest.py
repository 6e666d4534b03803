"""Test-wide settings (no network beyond a local Meshcat, a headless matplotlib) and what several
test files share (``from conftest import contact_truth``): the brute-force contact truth and a
motion capture without dropouts."""

import os

import numpy as np

os.environ.setdefault("DRAKE_ALLOW_NETWORK", "meshcat")
os.environ.setdefault("MPLBACKEND", "Agg")


def contact_truth(plant, plant_context, box_index, paddle_indices) -> list:
    """Brute force from the plant's contact results: [touching (2), normal force on the box (2)
    [N], support (1: the box touches something that is not a paddle), the paddles' net force on
    the box (3) [N]]."""
    results = plant.get_contact_results_output_port().Eval(plant_context)
    summary = [0.0] * 8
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
                summary[5:8] = (np.array(summary[5:8]) + on_box).tolist()
                break
        else:
            summary[4] = 1.0
    return summary


def mocap_without_dropouts(**fields):
    """A MocapConfig with the dropouts off unless ``fields`` turn them on (its other defaults
    kept): a sensor test turns on only the imperfection it checks."""
    from handover_drake.sensing.config import MocapConfig

    return MocapConfig(**{"dropout_probability": 0.0, "occluded_dropout_probability": 0.0, **fields})
