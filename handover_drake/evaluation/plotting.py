"""Figures (matplotlib, headless-safe).  Imported lazily so the core never needs a display."""

from pathlib import Path


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "png"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Lay ``fig`` out, write it to ``path`` (its folder made if needed) and close it."""
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    _pyplot().close(fig)
    return path


def plot_example_1d(results: dict, path: str | Path, title: str = "") -> Path:
    """One column per run: x and x^e, the control u, the distances, the mode and P.

    ``results`` maps a panel title to an :class:`~handover_drake.example_1d.builder.Example1dResult`.
    Writes a PNG to ``path`` and returns it.
    """
    plt = _pyplot()
    columns = len(results)
    fig, axes = plt.subplots(4, columns, figsize=(4.2 * columns, 9.5), sharex=True, squeeze=False)
    for col, (label, result) in enumerate(results.items()):
        delta = result.scenario.estimator.contact_distance
        ax = axes[0, col]
        ax.plot(result.t, result.x, label="x (system)")
        ax.plot(result.t, result.x_e, label="x$^e$ (agent)")
        switches = result.metrics["switches"]
        ax.set_title(f"{label}\n{switches} switch{'es' if switches != 1 else ''}")
        ax.set_ylabel("state")
        ax.legend(loc="upper left", fontsize=8)
        ax = axes[1, col]
        ax.plot(result.t, result.u, color="tab:red", lw=0.8)
        ax.set_ylabel("u")
        ax = axes[2, col]
        if result.distance_measured is not None:
            ax.plot(result.t, result.distance_measured, ".", ms=1, color="0.6", label="r measured")
        ax.plot(result.t, abs(result.x - result.x_e), color="tab:blue", label="true |x - x$^e$|")
        ax.axhline(delta, color="k", ls="--", lw=0.8, label="δ")
        ax.set_ylim(0, 0.1)
        ax.set_ylabel("distance")
        ax.legend(loc="upper right", fontsize=7)
        ax = axes[3, col]
        ax.step(result.t, result.mode, where="post", color="k", label="mode (1 = contact)")
        if result.contact_probability is not None:
            ax.plot(result.t, result.contact_probability, color="tab:green", lw=0.8, label="P(D ≤ δ)")
        true_contact = abs(result.x - result.x_e) <= delta
        ax.fill_between(result.t, 0, 1.05, where=true_contact, color="tab:blue", alpha=0.12, label="true D ≤ δ")
        ax.set_ylim(-0.05, 1.1)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("mode / P")
        ax.legend(loc="center right", fontsize=7)
    if title:
        fig.suptitle(title)
    return save_figure(fig, path, dpi=110)


def plot_handover(result, path: str | Path) -> Path:
    """A figure like the paper's Fig. 5 for a hand-over run.

    Panels: box and paddle positions (true) with the measured markers; the measured distance
    against delta; contact and separation probability with the mode and phase; the true contact
    state and normal forces from Drake's contact results.
    """
    plt = _pyplot()
    t = result.t
    logs = result.logs
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    ax = axes[0]
    box = logs["box_state"]
    for k, axis in enumerate("xyz"):
        line = ax.plot(t, box[4 + k], label=f"box {axis}")[0]
        ax.plot(t, logs["markers_measured"][k], ".", ms=1, color=line.get_color(), alpha=0.4)
        ax.plot(t, logs["paddle_positions"][k], "--", lw=0.8, color=line.get_color())
    ax.set_ylabel("position [m]")
    ax.set_title("box (solid), left paddle (dashed), left marker measured (dots)")
    ax.legend(loc="upper right", fontsize=8, ncol=3)
    ax = axes[1]
    delta = result.scenario.estimator.contact_distance
    if "distance_measured" in logs:
        ax.plot(t, logs["distance_measured"][0], ".", ms=1.5, color="0.5", label="r measured (stacked)")
    if "distance_mean" in logs:
        ax.plot(t, logs["distance_mean"][0], color="tab:blue", lw=1, label="window mean")
    ax.axhline(delta, color="k", ls="--", lw=0.8, label="δ")
    ax.set_ylim(delta - 0.03, delta + 0.12)
    ax.set_ylabel("distance [m]")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[2]
    if "contact_probability" in logs:
        ax.plot(t, logs["contact_probability"][0], color="tab:green", label="P(D ≤ δ)")
    if "separation_probability" in logs:
        ax.plot(t, logs["separation_probability"][0], color="tab:orange", lw=0.8, label="P(D > δ), lower bound")
    ax.step(t, logs["mode"][0], where="post", color="k", label="mode (1 = contact)")
    if "phase" in logs:
        ax.step(t, logs["phase"][0] / 8.0, where="post", color="tab:purple", lw=0.8, alpha=0.7, label="phase / 8")
    ax.set_ylim(-0.05, 1.1)
    ax.set_ylabel("probability / mode")
    ax.legend(loc="center right", fontsize=8)
    ax = axes[3]
    touching = logs["paddle_in_contact"]
    ax.fill_between(t, 0, 1, where=(touching[0] > 0.5) & (touching[1] > 0.5), color="tab:blue", alpha=0.15,
                    label="both paddles touch (Drake)", transform=ax.get_xaxis_transform())
    force = logs["paddle_normal_force"]
    ax.plot(t, force[0], label="left normal force")
    ax.plot(t, force[1], label="right normal force")
    ax.set_ylabel("force [N]")
    ax.set_xlabel("t [s]")
    ax.legend(loc="upper right", fontsize=8)
    m = result.metrics
    delay = m["detection_delay_s"]
    delay = "none" if delay is None else f"{1000 * delay:.0f} ms"
    if "taken" in m:  # the task ended by presenting: the take, not the placing
        release = m["take_release_delay_s"]
        outcome = (f"{'taken' if m['taken'] else 'not taken'}, released "
                   f"{'never' if release is None else f'{1000 * release:.0f} ms after the pull'}")
    elif m.get("gave_up"):
        outcome = "gave up (the person kept the box)"
    else:
        outcome = f"placed error {100 * m['placed_error_m']:.1f} cm, tilt {m['tilt_deg']:.1f}°"
    fig.suptitle(f"hand-over: {m['switches']} switches, detection delay {delay}, {outcome}")
    return save_figure(fig, path, dpi=100)


def plot_surface(result, path: str | Path) -> Path:
    """The surface-contact run (paper Fig. 1) in four panels: the pad's height over the table
    and its desired one; the measured signed distance against delta; the probabilities with the
    mode and the phase; Drake's true contact and the normal force against the commanded one."""
    plt = _pyplot()
    t, logs, m = result.t, result.logs, result.metrics
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    table_z = result.scenario.scene.table_pose.xyz[2]
    ax = axes[0]
    ax.plot(t, 1000 * (logs["pad_position"][2] - table_z), label="pad face (true)")
    ax.plot(t, 1000 * (logs["pose_desired"][6] - table_z), "--", lw=0.8, label="desired")
    ax.set_ylabel("height over table [mm]")
    ax.set_ylim(-20, 100)
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[1]
    delta = result.scenario.estimator.contact_distance
    ax.plot(t, 1000 * logs["distance_measured"][0], ".", ms=1, color="0.5", label="signed distance measured")
    ax.axhline(1000 * delta, color="k", ls="--", lw=0.8, label="δ")
    ax.set_ylim(-10, 40)
    ax.set_ylabel("distance [mm]")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[2]
    ax.plot(t, logs["contact_probability"][0], color="tab:green", label="P(D ≤ δ)")
    ax.plot(t, logs["separation_probability"][0], color="tab:orange", lw=0.8, label="P(D > δ)")
    ax.step(t, logs["mode"][0], where="post", color="k", label="mode (1 = contact)")
    ax.step(t, logs["phase"][0] / 6.0, where="post", color="tab:purple", lw=0.8, alpha=0.7, label="phase / 6")
    ax.set_ylim(-0.05, 1.1)
    ax.set_ylabel("probability / mode")
    ax.legend(loc="center right", fontsize=8)
    ax = axes[3]
    ax.fill_between(t, 0, 1, where=logs["contact"][0] > 0.5, color="tab:blue", alpha=0.15,
                    label="pad touches the table (Drake)", transform=ax.get_xaxis_transform())
    ax.plot(t, logs["contact"][1], lw=0.8, label="normal force")
    ax.plot(t, logs["normal_force_command"][0], "--", lw=0.8, color="k", label="commanded (u1)")
    ax.set_ylabel("force [N]")
    ax.set_xlabel("t [s]")
    ax.legend(loc="upper right", fontsize=8)

    def ms(value):
        return "none" if value is None else f"{1000 * value:.0f} ms"

    peak = m["peak_impact_force_n"]
    peak = "no touch" if peak is None else f"peak impact {peak:.1f} N"
    fig.suptitle(f"surface contact: make {ms(m['make_delay_s'])}, break {ms(m['break_delay_s'])} after the true "
                 f"event, {peak}, {m['switches']} switches")
    return save_figure(fig, path, dpi=110)
