"""Plots of a screening: the fuel-vs-clutch-count Pareto front and the top designs' fuel bars."""

from __future__ import annotations

from matplotlib.figure import Figure

from ._files import save_figure

__all__ = ["plot_pareto", "plot_top_fuel"]


def plot_pareto(result, path):
    """Best evaluated fuel per clutch count, one colour per effective gear count.

    Parameters
    ----------
    result : ScreenResult
    path : path-like
        Output PNG.

    Returns
    -------
    pathlib.Path
    """
    front = result.pareto()
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    for n, g in front.groupby("n_pgs_effective"):
        ax.plot(g["n_clutches"], g["total_fuel_g"], "o-", label=f"{n} PG")
    ax.set_xlabel("clutches")
    ax.set_ylabel("fuel (weighted) [g]")
    ax.set_title("best evaluated design per clutch count")
    ax.legend()
    fig.tight_layout()
    return save_figure(fig, path)


def plot_top_fuel(result, path, k: int | None = None):
    """Fuel of the top designs (horizontal bars, best on top).

    Parameters
    ----------
    result : ScreenResult
    path : path-like
        Output PNG.
    k : int, optional
        Number of bars (default: the result's top).

    Returns
    -------
    pathlib.Path
    """
    rows = [r for r in result.top(k) if r["total_fuel_g"] is not None]
    fig = Figure(figsize=(7, 0.3 * len(rows) + 1.5))
    ax = fig.add_subplot()
    ax.barh(range(len(rows)), [r["total_fuel_g"] for r in rows], color="tab:blue")
    ax.set_yticks(range(len(rows)), [f"{r['rank']}. {r['design']}" for r in rows], fontsize=6)
    ax.invert_yaxis()
    lo = min((r["total_fuel_g"] for r in rows), default=0.0)
    ax.set_xlim(lo * 0.97, None)
    ax.set_xlabel("fuel (weighted) [g]")
    fig.tight_layout()
    return save_figure(fig, path)
