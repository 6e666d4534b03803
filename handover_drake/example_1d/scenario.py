"""The 1-D example's scenario: every number of one run, as ``diagrams/example_1d.yaml`` fills it in
(:func:`load_example_1d`), with its defaults and checks (the diagram is built by
:mod:`~handover_drake.example_1d.builder`).
"""

# No ``from __future__ import annotations``: Example1dScenario is read by yaml_load_typed.
import dataclasses
import math
from pathlib import Path
from typing import ClassVar

from handover_drake import scenario_file
from handover_drake.criterion import config as sc
from handover_drake.paths import DIAGRAMS_DIR
from handover_drake.scenario_file import load_scenario

__all__ = ["DEFAULT_SCENARIO", "Example1dScenario", "load_example_1d"]

DEFAULT_SCENARIO = DIAGRAMS_DIR / "example_1d.yaml"
"""The packaged scenario of the paper's Fig. 2."""


@dataclasses.dataclass
class Example1dScenario:
    """Everything that defines one run of the 1-D example."""

    duration: float = 2.0
    """Simulated time [s]."""
    period: float = 1e-3
    """Sample time of the sensors, the estimator and the selector [s] (the paper gives none)."""
    system_noise_std: float = 0.007
    """sigma: standard deviation of the noise on the measured x [m]."""
    agent_noise_std: float = 0.007
    """sigma^e: standard deviation of the noise on the measured x^e [m]."""
    seed: int = 0
    """Random seed; the two sensors use streams 2*seed and 2*seed + 1."""
    estimator: sc.ContactProbabilityEstimator = dataclasses.field(
        default_factory=lambda: sc.ContactProbabilityEstimator(window_size=30, contact_distance=0.02, mode="chi")
    )
    """The windowed contact probability (T_k = 30, delta = 0.02, the chi reading for d = 1)."""
    selector: sc.Selector = dataclasses.field(default_factory=sc.ConfidenceSelector)
    """The transition rule: ConfidenceSelector (eq. 9), ThresholdSelector (eq. 2), ..."""

    LIMITS: ClassVar[dict] = {
        "duration": scenario_file.above(0),
        "period": scenario_file.above(0),
        "system_noise_std (sigma)": scenario_file.at_least(0),
        "agent_noise_std (sigma^e)": scenario_file.at_least(0),
        "seed": scenario_file.integer_at_least(0),
    }
    """What the scenario's own fields accept; the estimator and the selector check their own."""

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raise InputError (a ValueError) naming the first bad field by its path, e.g.
        ``estimator.window_size (T_k) must be an integer >= 2, got 1`` (YAML loading bypasses
        __init__)."""
        scenario_file.check_limits(self, self.LIMITS)
        self.estimator.validate("estimator")
        self.selector.validate("selector")

    @property
    def difference_noise_std(self) -> float:
        """sigma~ = sqrt(sigma^2 + sigma_e^2), the noise of x - x^e per axis."""
        return math.hypot(self.system_noise_std, self.agent_noise_std)


def load_example_1d(path: str | Path = DEFAULT_SCENARIO) -> Example1dScenario:
    """Read an :class:`Example1dScenario` from a YAML file."""
    return load_scenario(Example1dScenario, path)
