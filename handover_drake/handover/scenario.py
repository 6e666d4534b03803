"""The hand-over scenario: every component and number of one run, as ``diagrams/handover.yaml``
fills it in (:func:`load_handover`).

Each entry is a config dataclass that keeps its defaults and its checks: ``validate(path)``
raises an :class:`~handover_drake.errors.InputError` naming the bad field by its path in the
file (``mocap.rate must be > 0, got 0.0``), against the entry's ``LIMITS``;
:meth:`HandoverScenario.validate` calls every entry's.
"""

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar, Optional

from handover_drake.contact.config import ContactControllerConfig
from handover_drake.criterion import config as sc
from handover_drake.errors import InputError
from handover_drake.free_space.config import FreeSpaceConfig
from handover_drake.free_space.normal_approach import NormalApproachParameters
from handover_drake.handover.config import CarrierConfig, HoldConfig, TakeConfig, TakerConfig, TaskConfig, TouchdownConfig
from handover_drake.handover.recorded_path import resolve_path_file
from handover_drake.paths import DIAGRAMS_DIR
from handover_drake import scenario_file as sf
from handover_drake.scenario_file import load_scenario
from handover_drake.scene.plant import SceneConfig
from handover_drake.sensing.config import MocapConfig

DEFAULT_SCENARIO = DIAGRAMS_DIR / "handover.yaml"

MARKER_OFFSET = 0.17
"""Distance of each marker inside the box from its grasp surface [m] (paper Fig. 5)."""

GRASP_TOLERANCE = 0.002
"""Per-paddle tolerance on top of the marker offset [m].  It must exceed what the criterion
needs to be confident at the true contact distance (about 2.3 standard errors of the window
mean: 0.6 mm at 1 mm noise, T_k = 15) plus small paddle misalignments, and stay small enough
that a paddle a millimetre short of the face is not taken for contact."""


def _default_free_space() -> FreeSpaceConfig:
    # gamma rises over the last ~0.4 m of the person's approach, so the paddles close in only as
    # the box arrives (not chasing it at the edge of the workspace).  They approach along the
    # grasp normals (free_space/normal_approach.py): hover 6 cm outside the faces, keeping out of
    # the box, and close only once aligned with it, at 5 cm/s over the last 8 mm, to 4 mm inside
    # the faces (a light press; u1 squeezes after the switch).  At 5 cm/s the 62 ms window mean
    # still lags the approach when the paddles touch (no early switch); slower would switch
    # before the second paddle touches.  While the box moves faster than 0.3 m/s, a waiting
    # paddle in its path steps sideways out of it (a fast walk from behind an arm otherwise runs
    # the box into that arm's plate: 117-291 N in the robustness matrix without it).
    return FreeSpaceConfig(coordination_radius=0.08, coordination_sharpness=30.0, standoff=-0.004,
                           approach=NormalApproachParameters(dodge_speed=0.3))


@dataclass
class HandoverScenario:
    """One run of the hand-over: every component and number."""

    duration: float = 14.0
    """Simulated time [s]."""
    seed: int = 0
    """Random seed: motion-capture noise and the person's start offset.  It is the built
    diagram's default; ``HandoverDiagram.run(seed)`` runs any other seed on the same diagram."""
    scene: SceneConfig = field(default_factory=SceneConfig)
    """The plant (arms, box, table); the box starts at the carrier's start position."""
    mocap: MocapConfig = field(default_factory=MocapConfig)
    carrier: CarrierConfig = field(default_factory=CarrierConfig)
    estimator: sc.ContactProbabilityEstimator = field(
        default_factory=lambda: sc.ContactProbabilityEstimator(
            window_size=15, contact_distance=math.sqrt(2.0) * (MARKER_OFFSET + GRASP_TOLERANCE), mode="normal"
        )
    )
    """The criterion over d = 6; delta is the stacked two-paddle distance, sqrt(2) x (offset +
    tolerance).  Its tick is the motion-capture period."""
    selector: sc.Selector = field(default_factory=lambda: sc.ConfidenceSelector(confidence=0.99, release=True))
    """The transition rule (YAML tag)."""
    free_space: FreeSpaceConfig = field(default_factory=_default_free_space)
    """u2: planner, IK and joint impedance gains."""
    contact: ContactControllerConfig = field(default_factory=ContactControllerConfig)
    """u1: projected inverse dynamics gains and friction model."""
    task: TaskConfig = field(default_factory=TaskConfig)
    """Carry, place and release (or present: ``task.finish``)."""
    hold: HoldConfig = field(default_factory=HoldConfig)
    """The HOLD phase: the compliant hold while the person holds, the grasp check before the carry."""
    taker: Optional[TakerConfig] = None
    """The person who takes the presented box (``task.finish: present``); None: nobody comes."""
    take: TakeConfig = field(default_factory=TakeConfig)
    """How the robots tell that the taker has the box (used only with a ``taker``)."""
    touchdown: TouchdownConfig = field(default_factory=TouchdownConfig)
    """How the robots know the box is down when placing it: by the clock or detected."""

    LIMITS: ClassVar[dict] = {"duration": sf.above(0), "seed": sf.integer_at_least(0)}
    """What the scenario's own fields accept; each entry checks its own (see :meth:`validate`)."""

    def validate(self) -> None:
        """Raise InputError (a ValueError) naming the first bad field by its path, e.g.
        ``mocap.rate must be > 0, got 0.0`` (YAML loading bypasses __init__): the scenario's own
        fields, then each entry's ``validate(path)`` with its field name as the path."""
        sf.check_limits(self, self.LIMITS)
        for name in ENTRIES:
            if getattr(self, name) is not None:  # an optional entry left out
                getattr(self, name).validate(name)


ENTRIES = ("scene", "mocap", "carrier", "estimator", "selector", "free_space", "contact", "task", "hold", "taker",
           "take", "touchdown")
"""The scenario's entries, each a config with its own ``validate(path)``, in the order checked."""


def field_limits(scenario: "HandoverScenario") -> dict:
    """Every range check of ``scenario`` by the field path a message names (``"mocap.rate"``,
    ``"selector.confidence (delta_p)"``; the selector's are those of its type), gathered from
    the entries' ``LIMITS``: what a user may set and what each accepts, in one table."""
    limits = dict(HandoverScenario.LIMITS)
    for name in ENTRIES:
        entry = getattr(scenario, name)
        if entry is not None:
            limits.update(_limits_of(name, entry))
    return limits


def _limits_of(path: str, config) -> dict:
    """``config``'s LIMITS by field path, and those of the configs nested in it (e.g.
    ``hold.monitor``, ``take.detector``, ``free_space.approach``)."""
    limits = {f"{path}.{key}": limit for key, limit in config.LIMITS.items()}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value) and hasattr(value, "LIMITS"):
            limits.update(_limits_of(f"{path}.{f.name}", value))
    return limits


def load_handover(path=DEFAULT_SCENARIO) -> HandoverScenario:
    """Read a :class:`HandoverScenario` from a YAML file.

    A recorded person's file (``carrier.path.file``, ``taker.path.file``) given by a relative name is resolved here,
    against the scenario file's folder first, then the working directory and the packaged
    ``diagrams/`` folder (:func:`~handover_drake.handover.recorded_path.resolve_path_file`), and
    stored as the path found; a name found nowhere is a one-line InputError naming the file.
    """
    scenario = load_scenario(HandoverScenario, path)
    for name in ("carrier", "taker"):
        person = getattr(scenario, name)
        if person is not None and person.has_recorded_path():
            try:
                found = resolve_path_file(person.path.file, base_dir=Path(path).parent, prefix=f"{name}.path.")
            except InputError as error:
                raise InputError(f"{path}: {error}") from None
            person.path = dataclasses.replace(person.path, file=str(found.resolve()))
    return scenario
