"""Where the replay's files go: an output folder that appears complete or not at all.

Everything is written into ``DIR.tmp-<pid>`` beside ``DIR`` and renamed to ``DIR`` only when
every file is finished; a failed or interrupted run removes its temporary folder, so a folder
called ``DIR`` is always a complete result. An existing ``DIR`` is refused unless
``overwrite`` (then it is replaced, again by renames, only once the new one is complete).

Also the deterministic text formats: the CSV (floats as Python ``repr``, the shortest text
that reads back as the same double; empty where there is no value) and the JSON summary.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .reader import ReplayError

CSV_NAME = "predictions.csv"
SUMMARY_NAME = "summary.json"
BAG_NAME = "results"
REPORT_PNG = "run_report.png"
GROWTH_MAP_PNG = "run_growth_map.png"

#: predictions.csv, in order (see docs/replay.md)
CSV_COLUMNS = (
    "time_ns",
    "distance_m",
    "speed_mps",
    "braking",
    "creepage",
    "axle_load_n",
    "critical_wavelength_m",
    "critical_frequency_hz",
    "growth_index",
    "status",
)


class OutputDir:
    """The output folder, written aside and renamed into place (see module docstring)."""

    def __init__(self, final: Path, overwrite: bool) -> None:
        self.final = Path(final)
        self.overwrite = overwrite
        if self.final.exists() or self.final.is_symlink():
            if not self.final.is_dir():
                raise ReplayError(f"{self.final}: exists and is not a directory")
            if not overwrite:
                raise ReplayError(f"{self.final}: exists already; give --overwrite to replace it")
        self.tmp = self.final.parent / f"{self.final.name}.tmp-{os.getpid()}"
        self._open = False

    def __enter__(self) -> Path:
        try:
            self.final.parent.mkdir(parents=True, exist_ok=True)
            if self.tmp.exists():
                shutil.rmtree(self.tmp)
            self.tmp.mkdir()
        except OSError as exc:
            raise ReplayError(f"{self.final}: cannot create: {exc.strerror or exc}") from None
        self._open = True
        return self.tmp

    def __exit__(self, exc_type: object, *rest: object) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.abort()

    def commit(self) -> None:
        old = self.final.parent / f"{self.final.name}.old-{os.getpid()}"
        try:
            if self.final.exists():
                if not self.overwrite:  # appeared while we ran
                    raise ReplayError(f"{self.final}: appeared while replaying; not replaced")
                os.replace(self.final, old)
            os.replace(self.tmp, self.final)
        except OSError as exc:
            self.abort()
            raise ReplayError(f"{self.final}: cannot move into place: {exc}") from None
        self._open = False
        shutil.rmtree(old, ignore_errors=True)

    def abort(self) -> None:
        if self._open:
            shutil.rmtree(self.tmp, ignore_errors=True)
            self._open = False


#: significant digits of the CSV's floats (relative rounding 5e-13; the results bag and
#: summary.json carry full doubles)
CSV_DIGITS = 12


def csv_rows(
    time_ns: NDArray[np.int64], floats: Sequence[NDArray[np.float64]], status: list[str]
) -> str:
    """CSV rows: the integer time, the float columns as ``%.12g`` ('' for NaN), the status.

    Formatted with one ``%`` over the whole batch (a third of the cost of formatting value by
    value); a float column's NaN is always preceded by a comma, and no status contains
    ",nan", so the NaN texts are blanked by one replace.
    """
    n = len(status)
    if not n:
        return ""
    row = "%d" + f",%.{CSV_DIGITS}g" * len(floats) + ",%s\n"
    flat = tuple(
        itertools.chain.from_iterable(
            zip(time_ns.tolist(), *(f.tolist() for f in floats), status, strict=True)
        )
    )
    return (row * n % flat).replace(",nan", ",")


def json_clean(value: Any) -> Any:
    """Plain JSON: numpy scalars to Python, NaN/inf to None, tuples to lists."""
    if isinstance(value, dict):
        return {str(k): json_clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_clean(v) for v in value.tolist()]
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


def write_json(path: Path, data: dict[str, Any]) -> None:
    path.write_text(json.dumps(json_clean(data), indent=2, allow_nan=False) + "\n", "utf-8")
