"""Figures as PNG bytes: pure matplotlib functions of arrays, rendered identically every time.

The Agg backend, fixed rcParams (DejaVu Sans, which matplotlib ships; a fixed dpi) and PNG
metadata without the software version make the bytes depend only on the data, so a report
regenerated from the same warehouse is byte-identical. Every function takes plain arrays and
labels and returns ``bytes``; none reads the warehouse.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

DPI = 100
RC = {
    "font.family": "DejaVu Sans",
    "font.size": 9.0,
    "axes.titlesize": 10.0,
    "axes.labelsize": 9.0,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
    "image.interpolation": "nearest",
    "path.simplify": False,
    "svg.hashsalt": "awh",
}
PALETTE = ("#2b6cb0", "#dd6b20", "#38a169", "#c53030", "#805ad5", "#d69e2e", "#319795",
           "#b83280", "#4a5568", "#718096")


@contextlib.contextmanager
def _style() -> Iterator[None]:
    """Matplotlib's own defaults plus :data:`RC`, whatever matplotlibrc the machine has."""
    with plt.rc_context():
        matplotlib.rcdefaults()
        matplotlib.rcParams.update(RC)
        yield


def _png(fig: Figure) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    plt.close(fig)
    return buffer.getvalue()


def _figure(width: float, height: float) -> tuple[Figure, object]:
    fig, ax = plt.subplots(figsize=(width, height), layout="constrained")
    return fig, ax


def colour(k: int) -> str:
    return PALETTE[k % len(PALETTE)]


def timeline(hours: Sequence[int], series: Sequence[tuple[str, ArrayLike]]) -> bytes:
    """Stacked bars of activities per hour.

    Parameters
    ----------
    hours : sequence of int, length H
        Hours of the day (0..23) on the x axis.
    series : sequence of (name, array of shape (H,))
        One stack per activity, in legend order.
    """
    with _style():
        fig, ax = _figure(8.0, 3.2)
        bottom = np.zeros(len(hours))
        for k, (name, values) in enumerate(series):
            values = np.asarray(values, dtype=float)
            ax.bar(hours, values, bottom=bottom, width=0.85, color=colour(k), label=name)
            bottom += values
        ax.set_xlim(-0.6, 23.6)
        ax.set_xticks(range(0, 24, 2))
        ax.set_xlabel("hour of the day")
        ax.set_ylabel("observations")
        if series:
            ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False)
        return _png(fig)


def hbars(names: Sequence[str], values: ArrayLike, xlabel: str) -> bytes:
    """Horizontal bars, first name on top."""
    values = np.asarray(values, dtype=float)
    with _style():
        fig, ax = _figure(8.0, 0.8 + 0.32 * max(len(names), 1))
        y = np.arange(len(names))[::-1]
        ax.barh(y, values, color=[colour(k) for k in range(len(names))])
        ax.set_yticks(y, labels=list(names))
        ax.set_xlabel(xlabel)
        return _png(fig)


def floor_map(objects: Sequence[tuple[str, float, float, float, float]],
              stand: tuple[ArrayLike, ArrayLike, ArrayLike],
              hands: tuple[ArrayLike, ArrayLike, ArrayLike], cell: float,
              robot: tuple[ArrayLike, ArrayLike] | None = None) -> bytes:
    """A top-down map of the key objects over two heat maps: where people stood, where hands went.

    Parameters
    ----------
    objects : sequence of (name, x, y, extent_x, extent_y), metres, map frame
        Drawn as outlines numbered from 1 in this order.
    stand, hands : (x, y, count), arrays of shape (n,)
        Grid cells (their lower-left corner, metres) and how many pose samples fell in each.
    cell : float
        Side of a grid cell, metres.
    robot : (x, y), arrays of shape (m,), optional
        Where the robot stood while observing.
    """
    xs = [o[1] for o in objects] + list(np.asarray(stand[0], float)) + list(
        np.asarray(hands[0], float))
    ys = [o[2] for o in objects] + list(np.asarray(stand[1], float)) + list(
        np.asarray(hands[1], float))
    x0, x1 = (min(xs) - 1.0, max(xs) + 1.0 + cell) if xs else (0.0, 1.0)
    y0, y1 = (min(ys) - 1.0, max(ys) + 1.0 + cell) if ys else (0.0, 1.0)
    with _style():
        fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.8), layout="constrained",
                                 sharex=True, sharey=True)
        for ax, (title, data, cmap) in zip(
                axes, (("where people stood (torso)", stand, "Blues"),
                       ("where hands went", hands, "Oranges")), strict=True):
            nx = max(int(np.ceil((x1 - x0) / cell)), 1)
            ny = max(int(np.ceil((y1 - y0) / cell)), 1)
            grid = np.zeros((ny, nx))
            gx = np.floor((np.asarray(data[0], float) - x0) / cell).astype(int)
            gy = np.floor((np.asarray(data[1], float) - y0) / cell).astype(int)
            inside = (gx >= 0) & (gx < nx) & (gy >= 0) & (gy < ny)
            np.add.at(grid, (gy[inside], gx[inside]), np.asarray(data[2], float)[inside])
            shown = np.ma.masked_where(grid == 0, np.log1p(grid))
            image = ax.imshow(shown, origin="lower", extent=(x0, x0 + nx * cell, y0,
                                                             y0 + ny * cell),
                              cmap=cmap, aspect="equal")
            fig.colorbar(image, ax=ax, shrink=0.75, label="log(1 + samples)")
            # Numbers, not names: names crowd where objects stand close (the key is a table).
            for k, (_name, x, y, ex, ey) in enumerate(objects, start=1):
                w, h = max(ex, 0.1), max(ey, 0.1)
                ax.add_patch(matplotlib.patches.Rectangle(
                    (x - w / 2, y - h / 2), w, h, fill=False, edgecolor="#1d2430", lw=1.0))
                ax.annotate(str(k), (x, y), xytext=(0, -9 if k % 2 else 9),
                            textcoords="offset points", ha="center", va="center",
                            fontsize=7, fontweight="bold", color="#1d2430")
            if robot is not None and len(np.asarray(robot[0])):
                ax.scatter(robot[0], robot[1], marker="^", s=18, color="#4a5568",
                           label="robot")
                ax.legend(loc="lower right", fontsize=7, frameon=False)
            ax.set_title(title)
            ax.set_xlabel("x (m)")
            ax.set_xlim(x0, x1)
            ax.set_ylim(y0, y1)
        axes[0].set_ylabel("y (m)")
        return _png(fig)


def matrix(values: ArrayLike, row_labels: Sequence[str], col_labels: Sequence[str],
           title: str, xlabel: str, ylabel: str, marks: Sequence[tuple[int, int]] = (),
           digits: int = 2, cmap: str = "viridis") -> bytes:
    """A heat map of a matrix with its values written in the cells.

    Parameters
    ----------
    values : array_like of shape (R, C)
    row_labels, col_labels : sequences of length R and C
    marks : (row, column) cells to outline (e.g. matched topic pairs)
    """
    values = np.asarray(values, dtype=float)
    rows, cols = values.shape if values.ndim == 2 else (0, 0)
    with _style():
        fig, ax = _figure(min(1.8 + 0.55 * max(cols, 1), 11.0),
                          min(1.4 + 0.36 * max(rows, 1), 12.0))
        if rows and cols:
            finite = values[np.isfinite(values)]
            top = float(finite.max()) if finite.size else 1.0
            image = ax.imshow(np.nan_to_num(values), cmap=cmap, aspect="auto", vmin=0.0,
                              vmax=top if top > 0 else 1.0)
            fig.colorbar(image, ax=ax, shrink=0.8)
            if rows * cols <= 400:
                for i in range(rows):
                    for j in range(cols):
                        v = values[i, j]
                        light = np.isfinite(v) and v > 0.6 * (top or 1.0)
                        ax.text(j, i, f"{v:.{digits}f}", ha="center", va="center",
                                fontsize=6, color="#1d2430" if light else "white")
            for i, j in marks:
                ax.add_patch(matplotlib.patches.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False,
                                                          edgecolor="#e53e3e", lw=1.6))
        ax.set_xticks(range(cols), labels=list(col_labels), rotation=90, fontsize=7)
        ax.set_yticks(range(rows), labels=list(row_labels), fontsize=7)
        ax.set_title(title)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.spines[["left", "bottom"]].set_visible(False)
        return _png(fig)


def scree(x: ArrayLike, y: ArrayLike, elbow: float | None, title: str, xlabel: str,
          ylabel: str) -> bytes:
    """A scree curve with its elbow marked."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    with _style():
        fig, ax = _figure(5.0, 3.2)
        ax.plot(x, y, marker="o", markersize=3, color=colour(0))
        if elbow is not None and len(x):
            k = int(np.argmin(np.abs(x - elbow)))
            ax.axvline(x[k], color=colour(3), lw=1, ls="--")
            ax.scatter([x[k]], [y[k]], s=50, color=colour(3), zorder=3,
                       label=f"elbow at {x[k]:g}")
            ax.legend(frameon=False)
        ax.set_title(title)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        return _png(fig)


def paired_bars(groups: Sequence[str], ours: ArrayLike, paper: ArrayLike, ylabel: str) -> bytes:
    """Ours beside the paper's, one pair of bars per group (NaN: no bar)."""
    ours, paper = np.asarray(ours, dtype=float), np.asarray(paper, dtype=float)
    x = np.arange(len(groups))
    with _style():
        fig, ax = _figure(6.0, 3.0)
        ax.bar(x - 0.2, np.nan_to_num(ours), width=0.4, color=colour(0), label="ours")
        ax.bar(x + 0.2, np.nan_to_num(paper), width=0.4, color="#a0aec0", label="paper")
        ax.set_xticks(x, labels=list(groups))
        ax.set_ylabel(ylabel)
        ax.legend(frameon=False)
        return _png(fig)
