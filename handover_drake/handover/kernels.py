"""Loading the controllers' compiled kernels before a simulation starts, not at their first tick.

Numba compiles the kernels once per install (``handover-drake compile``) and caches the machine
code next to the sources; a process still has to load each one at its first call, about 0.2 s
for all of them. Loaded lazily, that happens inside the simulation: at the first IK tick, and at
the first contact tick, the moment a live run at real time can least afford a hitch. The
hand-over's and the LCM controller's builders call :func:`load_compiled_kernels` first.
"""

from __future__ import annotations

import functools
import time


@functools.cache
def load_compiled_kernels() -> float:
    """Load (or compile, if the cache is empty) every kernel a hand-over runs, by running the
    same code paths once (an IK tick, eq. (18), planner ticks, a few contact-controller ticks, a sensor's
    generator, the paddle positions, an estimator tick); once per process.
    Returns the seconds it took (0 with ``HANDOVER_DRAKE_KERNELS=reference``: nothing to load)."""
    from handover_drake import kernel_mode

    if not kernel_mode.COMPILED:
        return 0.0
    import numpy as np

    from handover_drake.contact.contact_kernels_warmup import compile_contact_kernels
    from handover_drake.criterion.contact_probability_estimator import ContactProbabilityEstimator
    from handover_drake.criterion.stats import CriterionParameters
    from pydrake.systems.analysis import Simulator
    from handover_drake.free_space.ik_kernel_warmup import compile_ik_kernel, compile_planner_kernel
    from handover_drake.scene.controller_plant import make_arms_plant
    from handover_drake.scene.paddle_positions import PaddlePositions
    from handover_drake.sensing.tick_generator import TickGenerator

    start = time.perf_counter()
    compile_ik_kernel()
    compile_planner_kernel()
    compile_contact_kernels()
    TickGenerator().at(0, 0)  # the sensors' per-sample generator
    arms = make_arms_plant()
    paddles = PaddlePositions(arms.plant, arms.paddle_frames)
    context = paddles.CreateDefaultContext()
    paddles.get_input_port().FixValue(context, np.zeros(2 * arms.plant.num_positions()))
    paddles.get_output_port().Eval(context)
    estimator = ContactProbabilityEstimator(CriterionParameters(6, 15, 0.17, 0.004), 1.0 / 240.0)
    context = estimator.CreateDefaultContext()
    for port in ("system_position", "agent_position"):
        estimator.GetInputPort(port).FixValue(context, np.zeros(6))
    Simulator(estimator, context).AdvanceTo(0.0)  # one tick (at t = 0): its compiled path
    signed = CriterionParameters(1, 15, 0.004, 0.001, noise_model="signed")
    estimator = ContactProbabilityEstimator(signed, 1.0 / 240.0, inputs="distance")  # a distance measurement's
    context = estimator.CreateDefaultContext()
    estimator.GetInputPort("distance").FixValue(context, [0.0])
    Simulator(estimator, context).AdvanceTo(0.0)
    return time.perf_counter() - start
