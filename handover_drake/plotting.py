"""Figures (matplotlib, headless-safe).  Imported lazily so the core never needs a display."""

from pathlib import Path


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "png"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_example_1d(results: dict, path: str | Path, title: str = "") -> Path:
    """One column per run: x and x^e, the control u, the distances, the mode and P.

    ``results`` maps a panel title to an :class:`~handover_drake.example_1d.Example1dResult`.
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
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
