"""The hand-over's robustness matrix: conditions x seeds, success rates, delays and forces.

A matrix file (default ``diagrams/robustness.yaml``) names a base scenario and a list of
conditions.  Each condition is a name plus overrides of the base scenario, written as the
scenario file would be (``carrier: {approach_duration: 1.5}``), and optionally a ``start`` given
relative to the scene's hand-over zone centre (``start: {distance: 0.8, azimuth_deg: -50,
height: -0.1}``; see :func:`start_position`)::

    scenario: handover.yaml            # relative to the matrix file
    conditions:
      - name: nominal
      - name: approach_1.5s
        overrides: {carrier: {approach_duration: 1.5}}
      - name: take                     # a condition may have its own base scenario
        scenario: handover_take.yaml

The overrides are merged into the base file's YAML (component tags such as
``!ThresholdSelector`` survive), checked field by field against :class:`HandoverScenario`
(an unknown field fails with one line naming the condition and the field: an
:class:`~handover_drake.errors.InputError`) and loaded with
:func:`~handover_drake.scenario_file.load_scenario`.  A task is then plain data: the merged YAML
text and some seeds (:class:`RunTask`), so any process, local or on a Dask cluster, builds the
condition's diagram once and runs each seed on it from a fresh Context, returning plain numbers
(:func:`run_seeds`).  Seeds are ``first_seed ..
first_seed + seeds - 1`` in every condition (common random numbers: the same seed draws the
same start offset and motion-capture noise wherever the condition leaves them alone).

A run *succeeds* (:func:`failure_reasons` is empty) when the person handed the box over, it
was not dropped, ended < 3 cm from the target and tilted < 5 deg, the mode switched exactly once
to contact and once back, and there was no false contact.  A run in which the robots gave up
(no contact within the task's ``approach_timeout``) is not a success, but is counted apart: a
*clean* give-up has no drop and no false contact.  Per condition (:func:`summarize`): success
rate, detection-delay median and p95 (first switch to contact after both pads touch),
release-delay p95, the peak free-space pad force (Drake's contact results, free mode, before the
release), the p95 of the box's speed when both pads touched, the runs with a false contact, a
drop or a give-up, and the slip events; placing conditions add the touchdown's delay p95, the
peak table force and the runs whose touchdown was detected, presenting ones the take's figures.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
import time
import types
import typing
from pathlib import Path

import numpy as np
import yaml

from handover_drake.errors import InputError
from handover_drake.evaluation import montecarlo as mc
from handover_drake.paths import DIAGRAMS_DIR

DEFAULT_MATRIX = DIAGRAMS_DIR / "robustness.yaml"
DEFAULT_SEEDS = 10

PLACED_TOLERANCE_M = 0.03
"""A successful run places the box closer than this to the target [m]."""
TILT_TOLERANCE_DEG = 5.0
"""... and tilted less than this [deg]."""

CONDITION_KEYS = ("name", "scenario", "overrides", "start")
START_KEYS = ("distance", "azimuth_deg", "height")


# --------------------------------------------------------------------------------------------
# YAML that keeps component tags (``!ConfidenceSelector``) through a load / merge / dump


@dataclasses.dataclass
class Tagged:
    """A YAML node with a local tag (``!Name``): the tag and the plain value under it."""

    tag: str
    value: object


class _Loader(yaml.SafeLoader):
    pass


class _Dumper(yaml.SafeDumper):
    pass


def _construct_tagged(loader, suffix, node):
    if isinstance(node, yaml.MappingNode):
        value = loader.construct_mapping(node, deep=True)
    elif isinstance(node, yaml.SequenceNode):
        value = loader.construct_sequence(node, deep=True)
    else:
        value = loader.construct_scalar(node)
    return Tagged("!" + suffix, value)


def _represent_tagged(dumper, data: Tagged):
    if isinstance(data.value, dict):
        return dumper.represent_mapping(data.tag, data.value)
    if isinstance(data.value, list):
        return dumper.represent_sequence(data.tag, data.value)
    return dumper.represent_scalar(data.tag, str(data.value))


_Loader.add_multi_constructor("!", _construct_tagged)
# YAML 1.1 (PyYAML) reads 1e-3 as a string; the scenario files are read by Drake as YAML 1.2,
# where it is a float: resolve floats the 1.2 way so a merge keeps them numbers.
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+][0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))
_Dumper.add_representer(Tagged, _represent_tagged)


def _load_yaml(text: str):
    return yaml.load(text, Loader=_Loader)


def _dump_yaml(data) -> str:
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=None)


def merge(base, override):
    """``override`` merged into ``base`` (neither is changed).

    Mappings merge key by key; a tagged override replaces a value with another tag and merges
    into one with the same tag; an untagged mapping merges into a tagged one (keeping its tag);
    anything else replaces.
    """
    if isinstance(override, Tagged):
        if isinstance(base, Tagged) and base.tag == override.tag:
            return Tagged(base.tag, merge(base.value, override.value))
        return override
    if isinstance(override, dict):
        if isinstance(base, Tagged):
            return Tagged(base.tag, merge(base.value, override))
        if isinstance(base, dict):
            out = dict(base)
            for key, value in override.items():
                out[key] = merge(base[key], value) if key in base else value
            return out
    return override


# --------------------------------------------------------------------------------------------
# Conditions


@dataclasses.dataclass(frozen=True)
class Condition:
    """One row of the matrix."""

    name: str
    """Its name in the table, the CSV and the figure."""
    overrides: dict
    """What it changes in the base scenario (plain YAML data; ``start`` already folded in)."""
    scenario_yaml: str
    """The merged scenario file's text: what a worker loads."""
    kind: str = "handover"
    """What the scenario is: "handover" or "surface" (a surface-contact scenario, paper Fig. 1)."""


@dataclasses.dataclass(frozen=True)
class RunTask:
    """Runs of one condition: picklable plain data (pydrake objects don't pickle)."""

    condition: str
    scenario_yaml: str
    seeds: tuple
    """The seeds to run, each from a fresh Context of one built diagram."""
    kind: str = "handover"


def start_position(centre, distance: float, azimuth_deg: float, height: float) -> list[float]:
    """The person's start (box centre) ``distance`` from the hand-over zone ``centre``.

    ``height`` is the start's z minus the centre's; ``azimuth_deg`` is measured in the
    horizontal plane from the robots' front (+x, where the person stands), positive towards +y
    (the left arm's side).  ``distance`` is the straight-line distance, so the horizontal part
    is sqrt(distance^2 - height^2).  (The default scenario's start, [1.1, 0.05, 0.35] around
    [0.55, 0, 0.45], is 0.56 m away at azimuth 5 deg and height -0.10 m.)
    """
    if not distance > abs(height):
        raise InputError(f"start distance {distance!r} must exceed |height| {abs(height)!r}")
    horizontal = math.sqrt(distance**2 - height**2)
    a = math.radians(azimuth_deg)
    c = np.asarray(centre, dtype=float)
    return [round(float(v), 6) for v in (c[0] + horizontal * math.cos(a), c[1] + horizontal * math.sin(a), c[2] + height)]


def _schema_of(hint, value):
    """The dataclass that a value of type ``hint`` is read as, or None (not a dataclass)."""
    if dataclasses.is_dataclass(hint):
        return hint
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(hint) if dataclasses.is_dataclass(a)]
        if isinstance(value, Tagged):
            named = [a for a in options if a.__name__ == value.tag[1:]]
            if not named:
                raise InputError(f"unknown component '{value.tag}'; valid: {', '.join(a.__name__ for a in options)}")
            return named[0]
        return options[0] if options else None  # Drake reads an untagged value as the first option
    return None


def check_fields(schema, data, path: str = "") -> None:
    """Raise ValueError naming the first field of ``data`` (YAML data) that ``schema`` lacks."""
    if isinstance(data, Tagged):
        data = data.value
    if not isinstance(data, dict):
        return
    hints = typing.get_type_hints(schema)
    for key, value in data.items():
        where = f"{path}{key}"
        if key not in hints:
            raise InputError(f"unknown field '{where}'")
        try:
            sub = _schema_of(hints[key], value)
        except ValueError as error:
            raise InputError(f"field '{where}': {error}") from None
        if sub is not None:
            check_fields(sub, value, where + ".")


def _leaves(data, path=()):
    """(path, value) of every leaf of YAML data (a tagged component counts as a leaf)."""
    if isinstance(data, dict) and data:
        for key, value in data.items():
            yield from _leaves(value, path + (key,))
    else:
        yield path, data


def _nest(path, value):
    return value if not path else {path[0]: _nest(path[1:], value)}


def _first_bad_field(base, overrides, schema) -> str | None:
    """The dotted name of the first override that does not load on its own into ``schema``
    (Drake's type errors do not name the field), or None."""
    from handover_drake.scenario_file import load_scenario

    for path, value in _leaves(overrides):
        try:
            load_scenario(schema, data=_dump_yaml(merge(base, _nest(path, value)))).validate()
        except ValueError:
            return ".".join(map(str, path))
    return None


def load_matrix(path=DEFAULT_MATRIX, base_scenario=None, duration: float | None = None) -> list[Condition]:
    """The conditions of a matrix file, each with its merged scenario text (checked to load).

    A condition's own ``scenario:`` (relative to the matrix file) replaces the file's base for
    it.  ``base_scenario`` overrides the file's ``scenario:`` entry; ``duration`` [s] sets every
    run's simulated time (short smoke runs; a condition may still set its own).  Errors are one-line
    ValueErrors naming the file, the condition and the field.
    """
    from handover_drake.handover.scenario import DEFAULT_SCENARIO
    from handover_drake.scenario_file import load_scenario

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"robustness matrix not found: {path}")
    try:
        spec = _load_yaml(path.read_text()) or {}
    except yaml.YAMLError as error:
        raise InputError(f"{path}: not valid YAML: {' '.join(str(error).split())}") from None
    if not isinstance(spec, dict) or set(spec) - {"scenario", "conditions"}:
        raise InputError(f"{path}: needs the keys 'scenario' (optional) and 'conditions' only")
    base_path = Path(base_scenario) if base_scenario else (
        path.parent / spec["scenario"] if spec.get("scenario") else DEFAULT_SCENARIO)
    if not base_path.is_file():
        raise FileNotFoundError(f"{path}: base scenario not found: {base_path}")
    kind, schema = _kind_of(base_path)
    bases = {}

    def base_of(file: Path) -> tuple[dict, list]:
        """(YAML data with the duration applied, hand-over zone centre) of a base scenario, read once."""
        if file not in bases:
            data = _load_yaml(file.read_text()) or {}
            if duration is not None:
                data = merge(data, {"duration": float(duration)})
            scenario = load_scenario(schema, file)
            bases[file] = data, getattr(scenario.scene, "handover_zone_centre", None)
        return bases[file]

    base_of(base_path)
    entries = spec.get("conditions") or []
    if not isinstance(entries, list) or not entries:
        raise InputError(f"{path}: 'conditions' must be a non-empty list")
    conditions, names = [], set()
    for k, entry in enumerate(entries):
        if not isinstance(entry, dict) or "name" not in entry:
            raise InputError(f"{path}: condition {k + 1} needs a 'name'")
        name = str(entry["name"])
        where = f"{path}: condition '{name}'"
        if name in names:
            raise InputError(f"{where}: duplicate name")
        names.add(name)
        unknown = [key for key in entry if key not in CONDITION_KEYS]
        if unknown:
            raise InputError(f"{where}: unknown key '{unknown[0]}' (valid: {', '.join(CONDITION_KEYS)})")
        own = entry.get("scenario")
        if own is not None and not (path.parent / str(own)).is_file():
            raise InputError(f"{where}: scenario not found: {path.parent / str(own)}")
        base, centre = base_of(path.parent / str(own) if own is not None else base_path)
        overrides = entry.get("overrides") or {}
        if not isinstance(overrides, dict):
            raise InputError(f"{where}: 'overrides' must be a mapping")
        if "start" in entry and kind != "handover":
            raise InputError(f"{where}: 'start' places the person of a hand-over; this matrix is of {kind} scenarios")
        if "start" in entry:
            start = entry["start"] or {}
            bad = [key for key in start if key not in START_KEYS] if isinstance(start, dict) else ["start"]
            if bad or set(start) != set(START_KEYS):
                raise InputError(f"{where}: 'start' needs exactly {', '.join(START_KEYS)}")
            try:
                position = start_position(centre, float(start["distance"]), float(start["azimuth_deg"]),
                                          float(start["height"]))
            except ValueError as error:
                raise InputError(f"{where}: {error}") from None
            overrides = merge(overrides, {"carrier": {"start_position": position}})
        try:
            check_fields(schema, overrides)
        except ValueError as error:
            raise InputError(f"{where}: {error}") from None
        text = _dump_yaml(merge(base, overrides))
        try:
            load_scenario(schema, data=text).validate()
        except ValueError as error:
            message = str(error).replace("<string>: ", "")
            field = _first_bad_field(base, overrides, schema)
            named = field is None or field in message  # the loader may name it already
            raise InputError(f"{where}: {'' if named else f'field {field!r}: '}{message}") from None
        conditions.append(Condition(name, overrides, text, kind))
    return conditions


def _kind_of(scenario_file: Path) -> tuple:
    """("handover", HandoverScenario) or ("surface", SurfaceScenario), by the file's content."""
    from handover_drake.handover.scenario import HandoverScenario
    from handover_drake.surface.config import SurfaceScenario, is_surface_file

    return ("surface", SurfaceScenario) if is_surface_file(scenario_file) else ("handover", HandoverScenario)


def scenario_text(path=None, overrides: dict | None = None) -> str:
    """The YAML text of a scenario file (default: the default hand-over) with ``overrides``
    merged in, as a worker loads it."""
    from handover_drake.handover.scenario import DEFAULT_SCENARIO, HandoverScenario

    data = merge(_load_yaml(Path(path or DEFAULT_SCENARIO).read_text()) or {}, overrides or {})
    check_fields(HandoverScenario, overrides or {})
    return _dump_yaml(data)


# --------------------------------------------------------------------------------------------
# Runs


def failure_reasons(metrics: dict) -> list[str]:
    """Why a run is not a success (empty: success); see the module docstring."""
    reasons = []
    if "taken" in metrics:
        return _take_failure_reasons(metrics)
    if metrics.get("gave_up"):
        # The box stayed with the person: placing and switching do not apply; safety does.
        reasons.append("gave up")
        reasons += ["dropped"] * bool(metrics.get("dropped")) + ["false contact"] * (metrics["false_contact_s"] > 0.0)
        return reasons
    if not metrics["handed_over"]:
        reasons.append("not handed over")
    if metrics.get("dropped"):
        reasons.append("dropped")
    if not metrics["placed_error_m"] < PLACED_TOLERANCE_M:
        reasons.append("placed off target")
    if not metrics["tilt_deg"] < TILT_TOLERANCE_DEG:
        reasons.append("tilted")
    if metrics["switches_to_contact"] != 1 or metrics["switches_to_free"] != 1:
        reasons.append("switch count")
    if metrics["false_contact_s"] > 0.0:
        reasons.append("false contact")
    if metrics.get("false_touchdown"):
        reasons.append("false touchdown")
    return reasons


def surface_failure_reasons(metrics: dict) -> list[str]:
    """Why a surface-contact run is not a success (:func:`~handover_drake.surface.metrics.surface_metrics`)."""
    reasons = []
    if metrics["make_delay_s"] is None:
        reasons.append("no make")
    if metrics["switches"] != 2:
        reasons.append("switch count")
    if metrics["false_contact_s"] > 0.0:
        reasons.append("false contact")
    if not metrics["lifted"]:
        reasons.append("not lifted")
    if not metrics["success"] and not reasons:
        reasons.append("wipe short")
    return reasons


def _surface_summary(name, mine) -> dict:
    make = [r["make_delay_s"] for r in mine if r.get("make_delay_s") is not None]
    breaks = [r["break_delay_s"] for r in mine if r.get("break_delay_s") is not None]
    impacts = [r["peak_impact_force_n"] for r in mine if r.get("peak_impact_force_n") is not None]
    ratios = [r["impact_ratio"] for r in mine if r.get("impact_ratio") is not None]
    return {
        "name": name, "runs": len(mine),
        "success_rate": sum(bool(r["success"]) for r in mine) / len(mine),
        "make_delay_p50_s": _percentile(make, 50), "make_delay_p95_s": _percentile(make, 95),
        "break_delay_p95_s": _percentile(breaks, 95),
        "peak_impact_force_n": max(impacts, default=None), "impact_ratio_max": max(ratios, default=None),
        "false_contact_runs": sum(r["false_contact_s"] > 0.0 for r in mine),
    }


def _take_failure_reasons(metrics: dict) -> list[str]:
    """A run that ends by presenting (paper Fig. 4 h): brought and held as a hand-over, then a
    taker who takes must end with the box (``taken``), and one who only grips and lets go, or
    pushes, must not get it (no release); nobody drops it, nothing is released without a grip."""
    reasons = []
    if not metrics["handed_over"]:
        reasons.append("not handed over")
    if metrics["switches_to_contact"] != 1:
        reasons.append("switch count")
    if metrics["false_contact_s"] > 0.0:
        reasons.append("false contact")
    if metrics.get("dropped"):
        reasons.append("dropped")
    if metrics.get("false_release"):
        reasons.append("false release")
    if metrics.get("taker_action", "take") == "take":
        if not metrics["taken"]:
            reasons.append("not taken")
    elif metrics.get("released"):
        reasons.append("released without a take")
    return reasons


def run_seeds(task: RunTask) -> list[dict]:
    """Build the task's diagram once, simulate each of its seeds on it, and return one CSV row
    per seed (plain numbers; a module-level, picklable function).

    A row: condition, seed, success, failure reasons, then every metric of
    :func:`~handover_drake.handover.metrics.handover_metrics`, and the wall time of the run
    (kept out of the CSV, which must not depend on the machine).
    """
    from handover_drake.scenario_file import load_scenario

    if task.kind == "surface":
        from handover_drake.surface.builder import build_surface_contact
        from handover_drake.surface.config import SurfaceScenario

        built = build_surface_contact(load_scenario(SurfaceScenario, data=task.scenario_yaml))
    else:
        from handover_drake.handover.builder import build_handover
        from handover_drake.handover.scenario import HandoverScenario

        built = build_handover(load_scenario(HandoverScenario, data=task.scenario_yaml))
    rows = []
    for seed in task.seeds:
        metrics = dict(built.run(int(seed)).metrics)
        wall = metrics.pop("wall_time_s")
        metrics.pop("sim_time_s", None)
        reasons = surface_failure_reasons(metrics) if task.kind == "surface" else failure_reasons(metrics)
        row = {"condition": task.condition, "seed": int(seed), "success": not reasons,
               "failures": "; ".join(reasons)}
        row.update({key: _plain(value) for key, value in metrics.items()})
        row["wall_time_s"] = float(wall)
        rows.append(row)
    return rows


def condition_tasks(conditions, seeds, workers: int) -> list[RunTask]:
    """The matrix as tasks: one per condition (one build), or, when there are fewer conditions
    than ``workers``, each condition's seeds split so that every worker has one."""
    parts = max(1, math.ceil(workers / max(1, len(conditions))))
    tasks = []
    for condition in conditions:
        for k in range(parts):
            chunk = tuple(seeds[k::parts])
            if chunk:
                tasks.append(RunTask(condition.name, condition.scenario_yaml, chunk, condition.kind))
    return tasks


def _plain(value):
    """numpy scalars to Python ones (rows travel between processes and into JSON)."""
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def run_matrix(conditions, seeds: int = DEFAULT_SEEDS, first_seed: int = 0, executor=None,
               workers: int = mc.DEFAULT_WORKERS, quiet: bool = False) -> list[dict]:
    """Every condition x seed, one row each (condition-major, then seed), on ``executor``
    (as :func:`~handover_drake.evaluation.montecarlo.map_tasks` takes it)."""
    if seeds < 1:
        raise InputError(f"seeds must be >= 1, got {seeds!r}")
    parallel = 1 if executor == "serial" else getattr(executor, "worker_count", workers)
    tasks = condition_tasks(conditions, [first_seed + k for k in range(seeds)], parallel)
    results = mc.map_tasks(run_seeds, tasks, executor, workers, label="robustness",
                           weights=[len(task.seeds) for task in tasks], quiet=quiet)
    rows = {(row["condition"], row["seed"]): row for result in results for row in result}
    return [rows[(c.name, first_seed + k)] for c in conditions for k in range(seeds)]


def summarize(rows) -> list[dict]:
    """One summary per condition, in the order the rows first name them (keys as ``--json``)."""
    out = []
    for name in dict.fromkeys(r["condition"] for r in rows):
        mine = [r for r in rows if r["condition"] == name]
        if "make_delay_s" in mine[0]:  # a surface-contact condition
            out.append(_surface_summary(name, mine))
            continue
        detection = [r["detection_delay_s"] for r in mine if r["detection_delay_s"] is not None]
        release = [r["release_delay_s"] for r in mine if r["release_delay_s"] is not None]
        touch = [r["box_speed_at_touch_mps"] for r in mine if r.get("box_speed_at_touch_mps") is not None]
        out.append({
            "name": name,
            "runs": len(mine),
            "success_rate": sum(bool(r["success"]) for r in mine) / len(mine),
            "detection_delay_p50_s": _percentile(detection, 50),
            "detection_delay_p95_s": _percentile(detection, 95),
            "release_delay_p95_s": _percentile(release, 95),
            "peak_free_space_force_n": max(float(r["peak_free_space_force_n"]) for r in mine),
            "false_contact_runs": sum(r["false_contact_s"] > 0.0 for r in mine),
            "dropped_runs": sum(bool(r["dropped"]) for r in mine),
            "gave_up_runs": sum(bool(r.get("gave_up")) for r in mine),
            "clean_give_up_runs": sum(bool(r.get("gave_up")) and not r["dropped"] and not r["false_contact_s"] > 0.0
                                      for r in mine),
            "box_speed_at_touch_p95_mps": _percentile(touch, 95),
            "slip_events": sum(int(r.get("slip_events") or 0) for r in mine),
        })
        if any("touchdown_delay_s" in r for r in mine):  # a placing condition: how the box came down
            touchdown = [r["touchdown_delay_s"] for r in mine if r.get("touchdown_delay_s") is not None]
            table = [r["peak_table_force_n"] for r in mine if r.get("peak_table_force_n") is not None]
            out[-1].update({
                "touchdown_delay_p95_s": _percentile(touchdown, 95),
                "peak_table_force_n": max(table, default=None),
                "touchdown_detected_runs": sum(bool(r.get("touchdown_detected")) for r in mine),
            })
        if any("taken" in r for r in mine):  # a presenting condition: the take's figures too
            delays = [r["take_release_delay_s"] for r in mine if r.get("take_release_delay_s") is not None]
            resistance = [r["peak_resistance_n"] for r in mine if r.get("peak_resistance_n") is not None]
            out[-1].update({
                "take_release_delay_p95_s": _percentile(delays, 95),
                "peak_resistance_p95_n": _percentile(resistance, 95),
                "false_release_runs": sum(bool(r.get("false_release")) for r in mine),
            })
    return out


def _percentile(values, q):
    return float(np.percentile(values, q)) if values else None


def failure_counts(rows, name: str) -> dict:
    """How often each failure reason occurs in a condition's runs."""
    counts = {}
    for r in rows:
        if r["condition"] == name and r["failures"]:
            for reason in r["failures"].split("; "):
                counts[reason] = counts.get(reason, 0) + 1
    return counts


# --------------------------------------------------------------------------------------------
# Output


def read_csv(path) -> list[dict]:
    """The rows of a CSV written by :func:`write_csv`, with their types back (bools, ints,
    floats, None for empty), e.g. to redraw the table and figure without running again."""
    def value(text):
        if text == "":
            return None
        if text in ("True", "False"):
            return text == "True"
        for kind in (int, float):
            try:
                return kind(text)
            except ValueError:
                pass
        return text

    with Path(path).open(newline="") as f:
        rows = [{k: value(v) for k, v in r.items()} for r in csv.DictReader(f)]
    for r in rows:  # text columns that can look like numbers
        r["condition"] = str(r["condition"])
        r["failures"] = r["failures"] or ""
    return rows


def csv_columns(rows) -> list[str]:
    """The CSV's columns: every key of the rows, in first-seen order, without the wall time."""
    columns = {}
    for r in rows:
        columns.update(dict.fromkeys(r))
    columns.pop("wall_time_s", None)
    return list(columns)


def write_csv(rows, path) -> Path:
    """One line per run; floats at full precision (repr), None as empty, so equal runs give
    byte-identical files."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=csv_columns(rows), extrasaction="ignore")
        writer.writeheader()
        for r in rows:
            writer.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return path


def format_table(summary, rows=None) -> str:
    """A markdown table of the summaries.  With ``rows``: the failure reasons, and how many runs
    the delay percentiles cover when some runs never switched (a delay exists only then)."""
    def num(value, scale=1.0, digits=2):
        return "–" if value is None else f"{scale * value:.{digits}f}"

    if summary and "make_delay_p50_s" in summary[0]:
        return _format_surface_table(summary, rows, num)
    head = ["condition", "runs", "success", "detection delay p50 / p95 [s]", "release delay p95 [s]",
            "peak free-space force [N]", "box speed at touch p95 [m/s]", "false contact", "dropped", "gave up",
            "slips"]
    if rows is not None:
        head.append("failures")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in summary:
        delay = f"{num(s['detection_delay_p50_s'])} / {num(s['detection_delay_p95_s'])}"
        if rows is not None:
            switched = sum(r["condition"] == s["name"] and r["detection_delay_s"] is not None for r in rows)
            if 0 < switched < s["runs"]:
                delay += f" ({switched} runs)"
        cells = [s["name"], str(s["runs"]), f"{100 * s['success_rate']:.0f}%", delay,
                 num(s["release_delay_p95_s"]), num(s["peak_free_space_force_n"], digits=0),
                 num(s["box_speed_at_touch_p95_mps"], digits=3), str(s["false_contact_runs"]), str(s["dropped_runs"]),
                 str(s["gave_up_runs"]), str(s["slip_events"])]
        lines.append(_table_row(cells, rows, s["name"]))
    return "\n".join(lines)


def _table_row(cells, rows, name) -> str:
    """A markdown row of ``cells``, with the condition's failure counts last when ``rows`` are given."""
    if rows is not None:
        counts = failure_counts(rows, name)
        cells = cells + [", ".join(f"{reason} ×{n}" for reason, n in counts.items()) or "–"]
    return "| " + " | ".join(cells) + " |"


def _format_surface_table(summary, rows, num) -> str:
    head = ["condition", "runs", "success", "make delay p50 / p95 [ms]", "break delay p95 [ms]",
            "peak impact [N]", "impact / commanded", "false contact"]
    if rows is not None:
        head.append("failures")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in summary:
        cells = [s["name"], str(s["runs"]), f"{100 * s['success_rate']:.0f}%",
                 f"{num(s['make_delay_p50_s'], 1e3, 0)} / {num(s['make_delay_p95_s'], 1e3, 0)}",
                 num(s["break_delay_p95_s"], 1e3, 0), num(s["peak_impact_force_n"], digits=1),
                 num(s["impact_ratio_max"]), str(s["false_contact_runs"])]
        lines.append(_table_row(cells, rows, s["name"]))
    return "\n".join(lines)


def plot_matrix(rows, summary, path, title: str = "") -> Path:
    """Success rate per condition (bars) and the detection delays of its runs (points, median
    and p95 marks, the target line: 0.3 s for a hand-over's, 40 ms for a surface's make)."""
    surface = bool(summary) and "make_delay_p50_s" in summary[0]
    delay_key, target = ("make_delay", 0.04) if surface else ("detection_delay", 0.3)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [s["name"] for s in summary]
    y = np.arange(len(names))
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 0.35 * len(names) + 1.6), sharey=True,
                                      gridspec_kw={"width_ratios": [1, 2]})
    rates = [100 * s["success_rate"] for s in summary]
    left.barh(y, rates, color=["tab:green" if r >= 95 else "tab:red" for r in rates])
    left.axvline(95, color="0.3", lw=0.8, ls="--")
    for k, rate in enumerate(rates):
        left.text(2, k, f"{rate:.0f}%", va="center", fontsize=7)
    left.set_xlim(0, 100)
    left.set_xlabel("success [%]")
    left.set_yticks(y, names, fontsize=8)
    left.invert_yaxis()
    for k, name in enumerate(names):
        delays = [r[f"{delay_key}_s"] for r in rows if r["condition"] == name and r[f"{delay_key}_s"] is not None]
        if delays:
            right.plot(delays, np.full(len(delays), k) + np.linspace(-0.2, 0.2, len(delays)), ".", ms=4, color="tab:blue")
        s = summary[k]
        if len(delays) < s["runs"]:  # runs that never switched have no delay to plot
            right.annotate(f"no switch: {s['runs'] - len(delays)}", (1.0, k), xycoords=("axes fraction", "data"),
                           xytext=(-4, 0), textcoords="offset points", ha="right", va="center", fontsize=7,
                           color="tab:red")
        for key, marker in ((f"{delay_key}_p50_s", "|"), (f"{delay_key}_p95_s", "x")):
            if s[key] is not None:
                right.plot(s[key], k, marker, color="k", ms=9)
    right.axvline(target, color="tab:red", lw=0.8, ls="--", label=f"{target:g} s")
    right.set_xscale("symlog", linthresh=0.1)
    delays = [r[f"{delay_key}_s"] for r in rows if r[f"{delay_key}_s"] is not None]
    right.set_xlim(min([0.0] + delays), max([1.0] + delays) * 1.3)
    right.set_xlabel("make delay after the pad touches [s] (| median, x p95)" if surface
                     else "detection delay after both pads touch [s] (| median, x p95)")
    right.grid(True, alpha=0.3)
    right.legend(fontsize=8, loc="lower right")
    if title:
        fig.suptitle(title, fontsize=9)
    from handover_drake.evaluation.plotting import save_figure

    return save_figure(fig, path, dpi=100)


def run_and_write(conditions, out, seeds: int = DEFAULT_SEEDS, first_seed: int = 0, executor=None,
                  workers: int = mc.DEFAULT_WORKERS, quiet: bool = False) -> dict:
    """Run the matrix, write ``robustness.csv`` and ``robustness.png`` into ``out``; returns
    ``{"rows", "summary", "csv", "figure", "wall_time_s"}``."""
    start = time.perf_counter()
    rows = run_matrix(conditions, seeds, first_seed, executor, workers, quiet)
    wall = time.perf_counter() - start
    summary = summarize(rows)
    out = Path(out)
    csv_path = write_csv(rows, out / "robustness.csv")
    kind = conditions[0].kind if conditions else "handover"
    figure = plot_matrix(rows, summary, out / "robustness.png",
                         title=f"{'surface-contact' if kind == 'surface' else 'hand-over'} robustness: "
                               f"{seeds} seeds per condition")
    return {"rows": rows, "summary": summary, "csv": str(csv_path), "figure": str(figure), "wall_time_s": wall}


# --------------------------------------------------------------------------------------------
# Speed


def _warm_up_handover() -> None:
    """Import the hand-over and build a tiny run (done once per process, outside a timing)."""
    run_seeds(RunTask("warm-up", scenario_text(overrides={"duration": 0.05}), (0,)))


def bench_handovers(quick: bool = False, executor: str | None = None, scheduler: str | None = None) -> dict:
    """Hand-overs per minute of wall time (``bench evaluation``): runs of the default scenario
    as the matrix runs them (:func:`run_seeds`: build from YAML text once per worker, simulate
    each seed, metrics), serial, on a 2-process pool, and on Dask when ``executor`` is "dask" or a
    ``scheduler`` is given (a 2-worker LocalCluster, or the cluster at ``scheduler``).

    Each run simulates ``handover_run_s`` seconds: the whole 14 s hand-over, or 3 s with
    ``quick`` (approach and switch only).  Imports and the first build happen outside the
    timing in every process.  The Dask figure uses 2 runs per connected worker.
    """
    duration = 3.0 if quick else 14.0
    text = scenario_text(overrides={"duration": duration})

    def per_minute(count, where):
        parallel = 1 if where == "serial" else getattr(where, "worker_count", mc.DEFAULT_WORKERS)
        tasks = [RunTask("bench", text, tuple(range(k, count, parallel))) for k in range(parallel)]
        start = time.perf_counter()
        mc.map_tasks(run_seeds, tasks, where, quiet=True)
        return 60.0 * count / (time.perf_counter() - start)

    _warm_up_handover()
    figures = {"handover_run_s": duration, "handovers_per_min_serial": per_minute(2, "serial")}
    pool = mc.make_executor(mc.DEFAULT_WORKERS)  # forked after the warm-up: the workers are warm too
    try:
        pool.submit(math.sqrt, 1.0).result()
        figures["handovers_per_min_parallel"] = per_minute(2 * mc.DEFAULT_WORKERS, pool)
    finally:
        pool.shutdown()
    if executor == "dask" or scheduler is not None:
        cluster = mc.make_executor(mc.DEFAULT_WORKERS, "dask", scheduler)
        try:
            cluster.run_on_workers(_warm_up_handover)
            workers = cluster.worker_count
            figures["handovers_per_min_dask"] = per_minute(2 * workers, cluster)
            figures["dask_workers"] = workers
        finally:
            cluster.shutdown()
    return figures
