"""Monte Carlo evaluation of the transition criteria against the baselines.

Two scenarios generate seeded trials of true and measured distance:

``approach6d`` (the paper's experiment in miniature)
    Two robot grasp points approach the object's two grasp points, touch, hold and let go.  The
    stacked difference of the two 3-D points (d = 6) has true norm D(t): D0 -> D_hold at the
    approach speed v (the rate at which D falls, m/s), held for ``hold_time``, then back to D0
    at v.  The object's grasp points are measured with per-axis Gaussian noise sigma (motion
    capture; the robot's come from forward kinematics and are taken as exact, so
    sigma~ = sigma), and r = ||x - x^e_measured||.  Each trial draws its own directions of
    approach and noise.  Defaults: delta = 0.02 m, D0 = 0.10 m (5 delta: nothing happens
    further out), D_hold = 0.005 m, hold 0.5 s, 240 Hz (the paper's motion capture).

``example1d`` (the paper's Fig. 2 example, *open loop*)
    The free-phase trajectory of the 1-D example, D(t) = |0.2 e^-t - 0.1| (u2 active), measured
    with sigma = sigma_e = 0.007 on both sides at 1 kHz over 1.2 s.  Until a criterion first
    switches, the closed loop follows exactly this trajectory, so the first-make metrics
    (false contact, detection delay, missed contact) are those of the closed loop.  After the
    first make the closed loop would change the trajectory (u1 pulls x onto x^e) and the
    open-loop true distance rises above delta again at 0.916 s: switch counts of this scenario
    are chatter on the open-loop trajectory, not closed-loop switches.  For those, use
    :func:`run_1d_closed_loop` (Drake simulations via :func:`handover_drake.example_1d.builder.
    simulate_example_1d`, ~0.3 s a trial).

Metrics per trial (a tick is a sample; a *make* is a free -> contact change, the initial mode
being free; the true contact interval is the ticks with D <= delta):

- false contact: some make happens at a tick where D > delta (premature contact on the
  approach, or a spurious re-contact after the release).  Staying in contact after the true
  release is not a false contact: it is measured as the release (break) delay.
- missed contact: no tick of the true contact interval is in contact mode.
- detection delay: time from the first tick with D <= delta to the first tick at or after it
  in contact mode (0 if already in contact; undefined for a missed trial).
- switches: number of mode changes in the trial (ideal: 2 with release, 1 latched).
- break delay: from the first tick after the contact interval (D > delta again) to the first
  tick at or after it in free mode (undefined if the criterion never lets go).

The sweep reports, per condition and criterion configuration, the false-contact and missed
rates, the median and 95th percentile of the delay, the mean switches and the median break
delay (:func:`sweep`), as rows for a CSV file (:func:`write_csv`) and a figure
(:func:`plot_frontiers`: median detection delay against false-contact rate, each criterion's
frontier over its own parameters).

Seeds and parallelism: trial i of a sweep with base seed s draws everything from
``numpy.random.default_rng(SeedSequence([s, i]))``, so a trial's numbers do not depend on how
trials are chunked or which worker runs them: serial and parallel runs agree exactly.  (The
same trial index draws the same standard normals in every condition, i.e. common random
numbers: differences between conditions are not sampling noise.)  Work is split into tasks of
``chunk`` trials for one condition; tasks run on any :class:`concurrent.futures.Executor`,
by default a ``ProcessPoolExecutor`` with 2 workers, and their results are put back in task
order.  On Dask (``--executor dask`` on the command line), :func:`make_executor` returns a
:class:`DaskExecutor`: a ``distributed.LocalCluster`` of ``workers`` processes with one thread
each, or, given a scheduler address, a client of that cluster::

    with montecarlo.open_executor("dask", workers=2, scheduler="tcp://scheduler:8786") as executor:
        rows = montecarlo.sweep(config, executor=executor)

The task function and its arguments are plain picklable module-level objects (Drake systems
are built inside the task), and the package must be importable on the workers.  Results do
not depend on the executor: each task's numbers come from its seeds alone.
``executor="serial"`` (or ``workers=1``) runs in-process.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import math
import os
import time
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path

import numpy as np

from handover_drake.criterion import batch as cr
from handover_drake.errors import InputError
from handover_drake.progress import Progress

DEFAULT_WORKERS = 2


# --------------------------------------------------------------------------------------------
# Scenarios


@dataclasses.dataclass(frozen=True)
class Approach6d:
    """Two 3-D grasp points approaching, touching, holding, releasing (d = 6); see module doc."""

    sigma: float = 0.002
    speed: float = 0.1
    contact_distance: float = 0.02
    start_distance: float = 0.10
    hold_distance: float = 0.005
    hold_time: float = 0.5
    rate: float = 240.0

    name = "approach6d"
    dimension = 6

    @property
    def noise_std(self) -> float:
        return self.sigma

    @property
    def period(self) -> float:
        return 1.0 / self.rate

    def true_distance(self) -> tuple[np.ndarray, np.ndarray]:
        """(t, D) on the sample grid."""
        if not self.speed > 0:
            raise ValueError(f"speed must be > 0, got {self.speed!r}")
        travel = (self.start_distance - self.hold_distance) / self.speed
        duration = 2 * travel + self.hold_time
        t = np.arange(int(math.floor(duration * self.rate)) + 1) / self.rate
        D = np.where(
            t < travel,
            self.start_distance - self.speed * t,
            np.where(t < travel + self.hold_time, self.hold_distance,
                     self.hold_distance + self.speed * (t - travel - self.hold_time)),
        )
        return t, D

    def measured(self, rngs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, D, r) with r of shape (len(rngs), steps): one generator per trial."""
        t, D = self.true_distance()
        r = np.empty((len(rngs), t.size))
        s = D / math.sqrt(2.0)  # each hand's share of the stacked distance
        for i, rng in enumerate(rngs):
            u = rng.standard_normal((2, 3))
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            diff = np.concatenate([s[:, None] * u[0], s[:, None] * u[1]], axis=1)  # x - x^e, (steps, 6)
            diff -= self.sigma * rng.standard_normal(diff.shape)  # x^e measured with noise
            r[i] = np.linalg.norm(diff, axis=1)
        return t, D, r


@dataclasses.dataclass(frozen=True)
class Example1d:
    """The 1-D example's free-phase trajectory with noise on both sides (open loop; module doc)."""

    sigma: float = 0.007
    sigma_e: float = 0.007
    contact_distance: float = 0.02
    duration: float = 1.2
    rate: float = 1000.0

    name = "example1d"
    dimension = 1

    @property
    def noise_std(self) -> float:
        return math.hypot(self.sigma, self.sigma_e)

    @property
    def speed(self) -> float:
        """|dD/dt| at the true make time t = ln(10/6): 0.2 e^-t = 0.12 m/s."""
        return 0.12

    @property
    def period(self) -> float:
        return 1.0 / self.rate

    def true_distance(self):
        t = np.arange(int(round(self.duration * self.rate)) + 1) / self.rate
        return t, np.abs(0.2 * np.exp(-t) - 0.1)

    def measured(self, rngs):
        t, _ = self.true_distance()
        x = 0.1 * t - 0.1 + 0.2 * np.exp(-t)
        xe = 0.1 * t
        r = np.empty((len(rngs), t.size))
        for i, rng in enumerate(rngs):
            noise = rng.standard_normal((2, t.size))
            r[i] = np.abs((x + self.sigma * noise[0]) - (xe + self.sigma_e * noise[1]))
        return t, np.abs(x - xe), r


SCENARIOS = {"approach6d": Approach6d, "example1d": Example1d}


def trial_rng(base_seed: int, index: int) -> np.random.Generator:
    """The generator of trial ``index``: SeedSequence([base_seed, index])."""
    return np.random.default_rng(np.random.SeedSequence([int(base_seed), int(index)]))


def trial_seed(base_seed: int, index: int) -> int:
    """A 32-bit integer seed of trial ``index`` (for Drake systems seeded by an integer)."""
    return int(np.random.SeedSequence([int(base_seed), int(index)]).generate_state(1)[0])


# --------------------------------------------------------------------------------------------
# Metrics


def trial_metrics(modes, D, t, contact_distance: float) -> dict:
    """Per-trial metrics (module docstring) of ``modes`` (trials, steps) on true distance ``D``."""
    modes = np.asarray(modes, dtype=np.int8)
    D = np.broadcast_to(np.asarray(D, dtype=float), modes.shape)
    t = np.asarray(t, dtype=float)
    inside = D <= contact_distance
    contact = modes == cr.CONTACT
    previous = np.concatenate([np.zeros(modes.shape[:-1] + (1,), bool), contact[..., :-1]], axis=-1)
    make = contact & ~previous
    false_contact = np.any(make & ~inside, axis=-1)
    has_truth = inside.any(axis=-1)
    missed = has_truth & ~np.any(contact & inside, axis=-1)
    steps = t.size
    idx = np.arange(steps)
    on = np.where(has_truth, np.argmax(inside, axis=-1), steps)
    after_on = idx >= on[..., None]
    first_contact = np.where(np.any(contact & after_on, axis=-1), np.argmax(contact & after_on, axis=-1), -1)
    delay = np.where((first_contact >= 0) & has_truth & ~missed, t[np.maximum(first_contact, 0)] - t[np.minimum(on, steps - 1)], np.nan)
    # release: the first tick after the contact interval's last tick
    last_in = np.where(has_truth, steps - 1 - np.argmax(inside[..., ::-1], axis=-1), -1)
    off = last_in + 1
    has_off = has_truth & (off < steps)
    after_off = idx >= off[..., None]
    free_after = ~contact & after_off
    first_free = np.where(np.any(free_after, axis=-1), np.argmax(free_after, axis=-1), -1)
    break_delay = np.where(has_off & (first_free >= 0), t[np.maximum(first_free, 0)] - t[np.minimum(off, steps - 1)], np.nan)
    return {
        "false_contact": false_contact,
        "missed": missed,
        "delay": delay,
        "switches": cr.switch_count(modes),
        "break_delay": break_delay,
    }


def summarize(per_trial: dict) -> dict:
    """Rates, delay median/p95, mean switches and median break delay of per-trial metrics."""
    delay = per_trial["delay"][~np.isnan(per_trial["delay"])]
    brk = per_trial["break_delay"][~np.isnan(per_trial["break_delay"])]
    n = int(per_trial["false_contact"].size)
    return {
        "trials": n,
        "false_contacts": int(np.count_nonzero(per_trial["false_contact"])),
        "false_contact_rate": float(np.mean(per_trial["false_contact"])),
        "missed_rate": float(np.mean(per_trial["missed"])),
        "delay_median": float(np.median(delay)) if delay.size else math.nan,
        "delay_p95": float(np.percentile(delay, 95)) if delay.size else math.nan,
        "switches_mean": float(np.mean(per_trial["switches"])),
        "break_delay_median": float(np.median(brk)) if brk.size else math.nan,
        "released_rate": float(brk.size / n) if n else math.nan,
    }


# --------------------------------------------------------------------------------------------
# Criterion grids


@dataclasses.dataclass(frozen=True)
class Config:
    """One point of a criterion's parameter grid: the family (plot line), its swept parameter."""

    family: str
    param: str
    value: float
    criterion: cr.Criterion


def criterion_grid(scenario, window_sizes=(5, 15, 30), confidences=(0.9, 0.99, 0.999),
                   modes=("normal", "chi", "exact"), release: bool = True, baselines: bool = True) -> list[Config]:
    """Every criterion over its own parameter, scaled to the scenario's delta and sigma~.

    threshold: threshold / delta in {1, 0.9, 0.8, 0.7, 0.6}; hysteresis: band of +-w sigma~
    around delta, w in {1, 2, 3, 4}; debounce: k in {1, 2, 3, 5, 8, 16, 32}; dwell: min_dwell in
    {0.02, 0.05, 0.1, 0.2, 0.5} s; CUSUM: h in {2, 5, 10, 20, 40} sigma~ with drift 0.5 sigma~;
    confidence (each estimator mode): T_k in ``window_sizes`` x delta_p in ``confidences``,
    releasing on the separation probability when ``release``.
    """
    delta, sigma, period, d = scenario.contact_distance, scenario.noise_std, scenario.period, scenario.dimension
    out = []
    if baselines:
        for f in (1.0, 0.9, 0.8, 0.7, 0.6):
            out.append(Config("threshold", "threshold/delta", f, cr.Criterion("threshold", dict(contact_distance=f * delta))))
        for w in (1, 2, 3, 4):
            if delta - w * sigma > 0:
                out.append(Config("hysteresis", "band/sigma", w, cr.Criterion(
                    "hysteresis", dict(enter_distance=delta - w * sigma, exit_distance=delta + w * sigma))))
        for k in (1, 2, 3, 5, 8, 16, 32):
            out.append(Config("debounce", "k", k, cr.Criterion("debounce", dict(contact_distance=delta, samples=k))))
        for dwell in (0.02, 0.05, 0.1, 0.2, 0.5):
            out.append(Config("dwell", "min_dwell", dwell, cr.Criterion(
                "dwell", dict(contact_distance=delta, min_dwell=dwell, period=period))))
        for h in (2, 5, 10, 20, 40):
            out.append(Config("cusum", "h/sigma", h, cr.Criterion(
                "cusum", dict(contact_distance=delta, drift=cr.DEFAULT_CUSUM_DRIFT_SIGMAS * sigma, threshold=h * sigma))))
    for mode in modes:
        for T in window_sizes:
            for p in confidences:
                crit = cr.Criterion("confidence", dict(
                    contact_distance=delta, noise_std=sigma, dimension=d, window_size=T, mode=mode,
                    confidence=p, release=release), label=f"confidence-{mode}")
                out.append(Config(f"confidence-{mode}", f"T_k={T},delta_p", p, crit))
    return out


# --------------------------------------------------------------------------------------------
# Tasks and executors


@dataclasses.dataclass(frozen=True)
class Task:
    """``trials`` (a range of trial indices) of one scenario, evaluated by every config."""

    scenario: object
    configs: tuple
    trials: tuple
    base_seed: int


def run_task(task: Task) -> list[dict]:
    """Per-trial metrics of every config on the task's trials (a module-level, picklable function)."""
    rngs = [trial_rng(task.base_seed, i) for i in task.trials]
    t, D, r = task.scenario.measured(rngs)
    return [trial_metrics(c.criterion.modes(r), D, t, task.scenario.contact_distance) for c in task.configs]


EXECUTORS = ("processes", "dask")
"""Kinds of executor :func:`make_executor` makes (``--executor`` on the command line)."""


class DaskExecutor(Executor):
    """A ``concurrent.futures.Executor`` on a Dask distributed cluster.

    With ``scheduler`` (an address such as ``tcp://10.0.0.5:8786``) it connects a
    ``distributed.Client`` to that running cluster; without, it starts a
    ``distributed.LocalCluster`` of ``workers`` worker processes with one thread each, listening
    on the loopback interface only, with no dashboard.  :meth:`shutdown` closes the client and
    the cluster it started (never a cluster it only connected to).
    """

    def __init__(self, scheduler: str | None = None, workers: int = DEFAULT_WORKERS):
        from distributed import Client, LocalCluster

        self.cluster = None
        if scheduler is None:
            # One thread per worker: the tasks are CPU-bound Python and Drake, and processes
            # sidestep the GIL just as the local process pool does.
            self.cluster = LocalCluster(n_workers=max(1, int(workers)), threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address=None)
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(scheduler)
            except OSError as error:  # unreachable, or not a scheduler
                raise InputError(f"cannot connect to the Dask scheduler at {scheduler}: {error}") from None
        # pure=False: every submitted task runs (no de-duplication by hashing the arguments).
        self._executor = self.client.get_executor(pure=False)

    @property
    def worker_count(self) -> int:
        """Workers currently connected to the scheduler."""
        return len(self.client.scheduler_info()["workers"])

    def run_on_workers(self, fn) -> None:
        """Run ``fn()`` once on every worker (e.g. imports, outside a timing)."""
        self.client.run(fn)

    def submit(self, fn, /, *args, **kwargs):
        return self._executor.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._executor.shutdown(wait=wait)
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def make_executor(workers: int = DEFAULT_WORKERS, kind: str = "processes", scheduler: str | None = None) -> Executor:
    """An executor of ``kind`` (:data:`EXECUTORS`): a process pool of ``workers`` processes (fork
    start: the workers inherit the imports), or a :class:`DaskExecutor` (a LocalCluster of
    ``workers``, or the cluster at ``scheduler``)."""
    import multiprocessing

    if kind not in EXECUTORS:
        raise InputError(f"unknown executor {kind!r}; valid: {', '.join(EXECUTORS)}")
    if kind == "dask":
        return DaskExecutor(scheduler, workers)
    if scheduler is not None:
        raise InputError("a scheduler address needs the dask executor (--executor dask)")
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("fork"))


@contextlib.contextmanager
def open_executor(kind: str | None = "processes", workers: int = DEFAULT_WORKERS, scheduler: str | None = None):
    """``with open_executor(...) as executor``: what :func:`map_tasks` takes, shut down on exit.

    ``kind`` None means "processes", or "dask" when a ``scheduler`` is given.  Processes with
    ``workers`` <= 1 yield "serial" (in this process).
    """
    kind = kind or ("dask" if scheduler else "processes")
    if kind == "processes" and workers <= 1 and scheduler is None:
        yield "serial"
        return
    executor = make_executor(workers, kind, scheduler)
    try:
        yield executor
    finally:
        executor.shutdown()


def map_tasks(fn, tasks, executor: Executor | str | None = None, workers: int = DEFAULT_WORKERS,
              label: str = "trials", weights=None, quiet: bool = False) -> list:
    """``[fn(task) for task in tasks]``, on ``executor`` (None: a new process pool of ``workers``;
    "serial" or workers <= 1: in this process), in task order, with a progress bar on stderr
    counting ``weights`` (default 1 per task)."""
    tasks = list(tasks)
    weights = [1] * len(tasks) if weights is None else list(weights)
    bar = Progress(sum(weights), label, quiet=quiet)
    results = [None] * len(tasks)
    if executor == "serial" or (executor is None and workers <= 1):
        for i, task in enumerate(tasks):
            results[i] = fn(task)
            bar.advance(weights[i])
        bar.close()
        return results
    own = executor is None
    pool = make_executor(workers) if own else executor
    try:
        futures = {pool.submit(fn, task): i for i, task in enumerate(tasks)}
        from concurrent.futures import as_completed

        for future in as_completed(futures):
            i = futures[future]
            results[i] = future.result()
            bar.advance(weights[i])
    finally:
        if own:
            pool.shutdown()
        bar.close()
    return results


# --------------------------------------------------------------------------------------------
# Sweeps


@dataclasses.dataclass
class SweepConfig:
    """A grid of conditions x criterion configurations.

    ``scenario`` is "approach6d" (grids over ``sigmas`` and ``speeds``) or "example1d" (one
    condition; ``sigmas`` are the per-side noise, speeds ignored).
    """

    scenario: str = "approach6d"
    trials: int = 200
    base_seed: int = 0
    sigmas: tuple = (0.001, 0.002, 0.004)
    speeds: tuple = (0.05, 0.1, 0.2)
    window_sizes: tuple = (5, 15, 30)
    confidences: tuple = (0.9, 0.99, 0.999)
    modes: tuple = ("normal", "chi", "exact")
    release: bool = True
    baselines: bool = True
    chunk: int = 50

    def conditions(self) -> list:
        if self.scenario == "approach6d":
            return [Approach6d(sigma=s, speed=v) for s in self.sigmas for v in self.speeds]
        if self.scenario == "example1d":
            return [Example1d(sigma=s, sigma_e=s) for s in self.sigmas]
        raise ValueError(f"unknown scenario {self.scenario!r}; valid: {', '.join(SCENARIOS)}")


def sweep(config: SweepConfig, executor: Executor | str | None = None, workers: int = DEFAULT_WORKERS,
          quiet: bool = False) -> list[dict]:
    """Run the sweep; one row per (condition, criterion configuration), in a fixed order."""
    if config.trials < 1 or config.chunk < 1:
        raise ValueError("trials and chunk must be >= 1")
    tasks, owners = [], []
    for ci, condition in enumerate(config.conditions()):
        configs = tuple(criterion_grid(condition, config.window_sizes, config.confidences, config.modes,
                                       config.release, config.baselines))
        for start in range(0, config.trials, config.chunk):
            trials = tuple(range(start, min(start + config.chunk, config.trials)))
            tasks.append(Task(condition, configs, trials, config.base_seed))
            owners.append(ci)
    results = map_tasks(run_task, tasks, executor, workers, label=f"sweep {config.scenario}",
                        weights=[len(t.trials) for t in tasks], quiet=quiet)
    rows = []
    for ci, condition in enumerate(config.conditions()):
        mine = [res for res, owner in zip(results, owners) if owner == ci]
        configs = next(t.configs for t, owner in zip(tasks, owners) if owner == ci)
        for k, c in enumerate(configs):
            per_trial = {key: np.concatenate([res[k][key] for res in mine]) for key in mine[0][k]}
            p = c.criterion.params
            row = {
                "scenario": condition.name,
                "sigma": condition.sigma,
                "noise_std": condition.noise_std,
                "speed": condition.speed,
                "contact_distance": condition.contact_distance,
                "family": c.family,
                "param": c.param,
                "value": c.value,
                "window_size": p.get("window_size", ""),
                "confidence": p.get("confidence", ""),
                "release": p.get("release", "") if c.criterion.kind == "confidence" else "",
            }
            row.update(summarize(per_trial))
            rows.append(row)
    return rows


CSV_COLUMNS = (
    "scenario", "sigma", "noise_std", "speed", "contact_distance", "family", "param", "value", "window_size",
    "confidence", "release", "trials", "false_contacts", "false_contact_rate", "missed_rate", "delay_median",
    "delay_p95", "switches_mean", "break_delay_median", "released_rate",
)


def write_csv(rows, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return path


def pareto(points):
    """Indices of the points (false-contact rate, delay) not dominated by another, by rate."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    keep, best = [], math.inf
    for i in order:
        if points[i][1] < best:
            keep.append(i)
            best = points[i][1]
    return keep


def plot_frontiers(rows, path, title: str = "", select=None) -> Path:
    """Median detection delay against false-contact rate; one frontier per criterion family.

    ``select(row) -> bool`` picks the condition (default: every row, which should then be one
    condition).  Faint markers: every configuration; line: the family's Pareto frontier.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in rows if select is None or select(r)]
    families = list(dict.fromkeys(r["family"] for r in rows))
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=100)
    for n, family in enumerate(families):
        mine = [r for r in rows if r["family"] == family and not math.isnan(r["delay_median"])]
        if not mine:
            continue
        pts = [(r["false_contact_rate"], 1e3 * r["delay_median"]) for r in mine]
        color = f"C{n % 10}"
        ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=10, color=color, alpha=0.3)
        front = [pts[i] for i in pareto(pts)]
        ax.plot([p[0] for p in front], [p[1] for p in front], "-o", ms=4, color=color, label=family)
    ax.set_xscale("symlog", linthresh=0.01)
    ax.set_xlim(-0.001, 1.05)
    ax.set_xlabel("false-contact rate (fraction of trials)")
    ax.set_ylabel("median detection delay [ms]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------------------------
# Closed-loop 1-D trials (Drake)


def _closed_loop_trial(args) -> dict:
    selector, base_seed, index = args
    from handover_drake.example_1d.builder import simulate_example_1d
    from handover_drake.example_1d.scenario import Example1dScenario

    result = simulate_example_1d(Example1dScenario(seed=trial_seed(base_seed, index), selector=selector))
    return result.metrics


def run_1d_closed_loop(trials: int, selector=None, base_seed: int = 0, executor=None,
                       workers: int = DEFAULT_WORKERS, quiet: bool = True) -> list[dict]:
    """Metrics of ``trials`` closed-loop Drake runs of the 1-D example (default selector:
    ConfidenceSelector), trial i seeded with :func:`trial_seed` (base_seed, i)."""
    from handover_drake.criterion import config as sc

    selector = sc.ConfidenceSelector() if selector is None else selector
    tasks = [(selector, base_seed, i) for i in range(trials)]
    return map_tasks(_closed_loop_trial, tasks, executor, workers, label="1-D closed loop", quiet=quiet)


# --------------------------------------------------------------------------------------------
# Speed


def bench_evaluation(quick: bool = False) -> dict:
    """Speed figures of the evaluation (wall clock; machines are noisy, compare ratios).

    (Hand-overs per minute: :func:`handover_drake.evaluation.robustness.bench_handovers`.)

    - ``mc_1d_trials_per_s_serial`` / ``_parallel``: closed-loop Drake trials of the 1-D example
      (2 s simulated each, the confidence selector) per second, in-process and on a 2-process
      pool.
    - ``mc_1d_offline_trials_per_s``: open-loop 1-D trials (1.2 s at 1 kHz) through the batch
      path, every default criterion, in-process.
    - ``batch_speedup_vs_loop``: the batch path over trials x steps against the per-sample
      Python loop (:func:`handover_drake.criterion.batch.modes_loop`) on the same 1-D trials and
      criteria; ``batch_equals_loop`` says whether they agreed.
    - ``parallel_equals_serial``: whether the pool's first trials gave the serial trials' metrics
      (the same seeds), so the two rates are of the same work.
    """
    trials = 4 if quick else 16
    run_1d_closed_loop(1, executor="serial", base_seed=1)  # imports and first-build costs outside the timing
    start = time.perf_counter()
    serial_metrics = run_1d_closed_loop(trials, executor="serial")
    serial = trials / (time.perf_counter() - start)
    pool = make_executor(DEFAULT_WORKERS)
    try:
        pool.submit(math.sqrt, 1.0).result()  # start the workers outside the timing
        start = time.perf_counter()
        parallel_metrics = run_1d_closed_loop(2 * trials, executor=pool)
        parallel = 2 * trials / (time.perf_counter() - start)
    finally:
        pool.shutdown()

    scenario = Example1d()
    crits = cr.default_criteria(scenario.contact_distance, scenario.noise_std, scenario.period, 1, 30, 0.99)
    n_batch = 20 if quick else 100
    rngs = [trial_rng(0, i) for i in range(n_batch)]
    t, D, r = scenario.measured(rngs)
    start = time.perf_counter()
    batch = [c.modes(r) for c in crits]
    batch_time = time.perf_counter() - start
    offline = n_batch / batch_time
    n_loop = 2 if quick else 5
    start = time.perf_counter()
    loop = [[cr.modes_loop(r[i], c) for i in range(n_loop)] for c in crits]
    loop_time = (time.perf_counter() - start) * n_batch / n_loop
    agree = all(np.array_equal(b[:n_loop], np.array(lo)) for b, lo in zip(batch, loop))
    figures = {
        "mc_1d_trials_per_s_serial": serial,
        "mc_1d_trials_per_s_parallel": parallel,
        "mc_1d_offline_trials_per_s": offline,
        "batch_speedup_vs_loop": loop_time / batch_time,
        "batch_equals_loop": bool(agree),
        "parallel_equals_serial": parallel_metrics[:trials] == serial_metrics,
        "workers": DEFAULT_WORKERS,
        "cpu_count": os.cpu_count(),
    }
    return figures
