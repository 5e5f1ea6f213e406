"""Plots of simulated runs (matplotlib, Agg backend; optional dependency)."""
from __future__ import annotations

import numpy as np

from marine_sim.errors import MarineSimError


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (raises MarineSimError if absent)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise MarineSimError("plotting needs matplotlib: pip install 'marine_sim[plot]'") from None
    return plt


def plot_run(rows: np.ndarray, header: list, path: str, title: str = "") -> None:
    """Track (North-East), depth, attitude and body velocities over time, as a PNG."""
    plt = pyplot()
    col = {name: i for i, name in enumerate(header)}
    t = rows[:, col["t"]]
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    ax[0, 0].plot(rows[:, col["y"]], rows[:, col["x"]])
    ax[0, 0].set_xlabel("East [m]")
    ax[0, 0].set_ylabel("North [m]")
    ax[0, 0].set_title("track")
    ax[0, 0].axis("equal")
    ax[0, 1].plot(t, rows[:, col["z"]])
    ax[0, 1].invert_yaxis()
    ax[0, 1].set_xlabel("t [s]")
    ax[0, 1].set_ylabel("depth z [m] (down)")
    for name in ("roll", "pitch", "yaw"):
        ax[1, 0].plot(t, np.degrees(rows[:, col[name]]), label=name)
    ax[1, 0].set_xlabel("t [s]")
    ax[1, 0].set_ylabel("attitude [deg]")
    ax[1, 0].legend()
    for name in ("u", "v", "w"):
        ax[1, 1].plot(t, rows[:, col[name]], label=f"{name} [m/s]")
    for name in ("p", "q", "r"):
        ax[1, 1].plot(t, rows[:, col[name]], "--", label=f"{name} [rad/s]")
    ax[1, 1].set_xlabel("t [s]")
    ax[1, 1].legend(ncol=2)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
