"""Learning-curve plots (PNG, matplotlib's Agg backend) for session folders."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = ["plot_curve"]


def plot_curve(path: str | os.PathLike, returns: Sequence[float], *, title: str = "",
               ylabel: str = "return", reference: float | None = None,
               ec: int | None = None, ap: float | None = None) -> Path:
    """Write a return-per-episode curve to ``path`` (PNG), atomically.

    Parameters
    ----------
    path : path-like
        Output file (``curve.png`` in a session folder).
    returns : sequence of float
        Performance per episode, episode 1 first.
    title, ylabel : str
        Labels.
    reference : float, optional
        A horizontal line (e.g. the reference controller's performance or the paper's AP).
    ec, ap : optional
        Marked on the plot when given.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    path = Path(path)
    r = np.asarray(returns, dtype=float)
    episodes = np.arange(1, r.size + 1)
    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=100)
    try:
        ax.plot(episodes, r, marker="o", markersize=3, linewidth=1.2, label="episode")
        if r.size >= 5:
            smooth = np.convolve(r, np.ones(5) / 5, mode="valid")
            ax.plot(episodes[4:], smooth, linewidth=2, alpha=0.7, label="mean of 5")
        if reference is not None:
            ax.axhline(reference, color="grey", linestyle="--", linewidth=1, label="reference")
        if ec is not None:
            ax.axvline(ec, color="green", linestyle=":", linewidth=1, label=f"EC = {ec}")
        if ap is not None:
            ax.axhline(ap, color="green", linestyle="-.", linewidth=1, label=f"AP = {ap:.4g}")
        ax.set_xlabel("episode")
        ax.set_ylabel(ylabel)
        if title:
            ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        # Fixed margins: tight_layout costs more than the whole plot.
        fig.subplots_adjust(left=0.12, right=0.97, bottom=0.14, top=0.9 if title else 0.96)
        tmp = path.with_name(path.name + ".tmp")
        fig.savefig(tmp, format="png")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
    return path
