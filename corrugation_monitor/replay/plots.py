"""The run's figures (matplotlib, Agg canvas, no pyplot state; imported only when plotting).

* ``run_report.png``: inputs (speed, creepage, axle load), critical wavelength and growth
  index against time (left) and distance (right), with the accumulated growth per stretch.
* ``run_growth_map.png``: the normalised growth rate over speed x wavelength at the run's
  median wheel load, with the run's operating points (speed, critical wavelength) on it.

PNG metadata is fixed (no software version, no date), so the same run gives the same files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..model.system import CorrugationModel
from ..model.table import TabulatedModel
from .run import CODE, PREDICTED
from .summary import BIN_M

MAX_POINTS = 6_000
_METADATA = {"Software": None}


def _canvas(width: float, height: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _stride(n: int) -> slice:
    return slice(None, None, max(1, -(-n // MAX_POINTS)))


def run_report(path: Path, c: dict[str, NDArray[Any]], title: str) -> None:
    fig = _canvas(13.0, 11.0)
    axes = fig.subplots(5, 2, sharex="col")
    t = c["time_ns"]
    t0 = t[0] if t.size else 0
    ts = (t - t0) / 1e9
    x = c["distance"] / 1000.0
    sl = _stride(t.size)
    status = c["status"]
    predicted = np.isin(status, PREDICTED)
    grows = status == CODE["ok"]

    def masked(values: NDArray[np.float64], keep: NDArray[np.bool_]) -> NDArray[np.float64]:
        return np.where(keep, values, np.nan)[sl]

    panels = (
        ("speed, m/s", c["speed"], np.isfinite(c["speed"]), "tab:blue"),
        ("creepage", c["creepage"], np.isfinite(c["creepage"]), "tab:orange"),
        ("axle load, kN", c["axle_load"] / 1000.0, np.isfinite(c["axle_load"]), "tab:green"),
        ("critical wavelength, mm", c["wavelength"] * 1000.0, grows, "tab:red"),
        ("growth index", c["growth_index"], predicted, "tab:purple"),
    )
    for row, (label, values, keep, colour) in enumerate(panels):
        for col, xs in enumerate((ts, x)):
            ax = axes[row, col]
            if row == 3:
                ax.plot(xs[sl], masked(values, keep), ".", ms=1.5, color=colour)
            else:
                ax.plot(xs[sl], masked(values, keep), lw=0.8, color=colour)
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.set_ylabel(label)
    # accumulated growth per stretch, on the distance side of the growth index panel
    ax = axes[4, 1].twinx()
    if x.size:
        which = np.floor(np.maximum(c["distance"], 0.0) / BIN_M).astype(np.int64)
        positive = np.where(predicted & (c["growth_index"] > 0), c["growth_index"], 0.0)
        acc = np.bincount(which, weights=positive * c["dx"])
        edges = np.arange(acc.size + 1) * BIN_M / 1000.0
        ax.stairs(acc, edges, fill=True, color="tab:gray", alpha=0.35)  # one artist per run
    ax.set_ylabel(f"growth per {BIN_M:g} m, m")
    axes[-1, 0].set_xlabel("time since start, s")
    axes[-1, 1].set_xlabel("distance, km")
    axes[0, 0].set_title("against time")
    axes[0, 1].set_title("against distance")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, format="png", metadata=_METADATA)


def growth_map(
    path: Path,
    c: dict[str, NDArray[Any]],
    evaluator: CorrugationModel | TabulatedModel,
    title: str,
) -> None:
    model = evaluator.model if isinstance(evaluator, TabulatedModel) else evaluator
    status = c["status"]
    grows = status == CODE["ok"]
    speed = c["speed"]
    good = np.isfinite(speed) & (speed > 0)
    v_max = float(np.nanmax(speed[good])) if good.any() else 30.0
    settings_min = max(0.5, float(np.nanmin(speed[grows])) if grows.any() else 1.0)
    speeds = np.linspace(min(settings_min, 0.9 * v_max), max(1.1 * v_max, 2.0), 120)
    axle = c["axle_load"][np.isfinite(c["axle_load"])]
    wheel = 0.5 * float(np.median(axle)) if axle.size else model.config.vehicle.wheel_load
    grid = model.grid
    spectrum = model.spectrum(speeds, wheel, 1e-3, grid)  # any creepage: normalised below
    peak = np.max(np.abs(spectrum), axis=1, keepdims=True)
    normalised = spectrum / np.where(peak > 0, peak, 1.0)
    fig = _canvas(9.0, 6.0)
    ax = fig.subplots()
    mesh = ax.pcolormesh(
        speeds, grid * 1000.0, normalised.T, cmap="RdBu_r", vmin=-1, vmax=1, shading="auto"
    )
    fig.colorbar(mesh, ax=ax, label="growth rate / max |growth rate| at that speed")
    sl = _stride(int(grows.sum()))
    ax.plot(
        speed[grows][sl],
        c["wavelength"][grows][sl] * 1000.0,
        ".",
        ms=2,
        color="k",
        alpha=0.5,
        label="run: critical wavelength at each speed message",
    )
    ax.set_xlabel("speed, m/s")
    ax.set_ylabel("wavelength, mm")
    ax.set_yscale("log")
    ticks = [
        w
        for w in (20, 25, 30, 40, 50, 60, 80, 100, 120, 150, 200)
        if grid[0] * 1e3 <= w <= grid[-1] * 1e3
    ]
    ax.set_yticks(ticks, [str(w) for w in ticks])
    ax.minorticks_off()
    ax.set_title(f"{title}\ngrowth map at wheel load {wheel / 1000:.1f} kN (the run's median)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, format="png", metadata=_METADATA)
