"""The replay loop: recorded inputs -> the node's input logic -> batched model -> outputs.

Per input message, in time order, exactly what the node does per callback: the value goes to
:meth:`Monitor.on_value` (scaling, refusals, staleness, standstill, nominal fall-backs), with
the message's log time as its stamp (the node stamps with its clock at reception; replayed
with sim time that is the same number). A good speed value yields a :class:`Request`. The
requests are collected and evaluated by :meth:`Monitor.evaluate` in batches, the same call
the node makes with a batch of one, and the model gives the same numbers for a state alone
or in a batch.

Diagnostics: the node publishes one at ``diagnostics_rate`` Hz from a timer. Here a report
is made every ``1/diagnostics_rate`` s of bag time from the first message on, before the
messages stamped at or after that tick, from the input state at that time and the outcome of
the last speed message before it (:class:`DiagnosticTracker`, as in the node).

What the node publishes for one speed message, the results bag carries at its stamp:
withheld or wheel slide: nothing; nothing grows: growth_index; else critical_wavelength,
critical_frequency, growth_index.
"""

from __future__ import annotations

import math
import struct
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from .. import __version__
from ..diagnostics import DiagnosticTracker
from ..inputs import NS, Channel, InputState, Monitor, Rejection, Request
from ..model.system import BatchPrediction, CorrugationModel, Prediction
from ..model.table import TabulatedModel
from ..settings import MonitorSettings
from .bagwriter import ResultsBag
from .outputs import CSV_COLUMNS, csv_rows
from .reader import BagSet
from .stage import CODE, LIVE, STATUSES, InputChunk, Tick

WAVELENGTH_TOPIC = "/corrugation/critical_wavelength"
FREQUENCY_TOPIC = "/corrugation/critical_frequency"
GROWTH_INDEX_TOPIC = "/corrugation/growth_index"
DIAGNOSTICS_TOPIC = "/diagnostics"

#: codes of the rows with a prediction (a growth index)
PREDICTED = (CODE["ok"], CODE["no_growth"])


@dataclass
class Columns:
    """Per speed message (one CSV row each), concatenated over the run."""

    time_ns: list[NDArray[np.int64]] = field(default_factory=list)
    distance: list[NDArray[np.float64]] = field(default_factory=list)
    dx: list[NDArray[np.float64]] = field(default_factory=list)
    speed: list[NDArray[np.float64]] = field(default_factory=list)
    braking: list[NDArray[np.float64]] = field(default_factory=list)
    creepage: list[NDArray[np.float64]] = field(default_factory=list)
    axle_load: list[NDArray[np.float64]] = field(default_factory=list)
    wavelength: list[NDArray[np.float64]] = field(default_factory=list)
    frequency: list[NDArray[np.float64]] = field(default_factory=list)
    growth_index: list[NDArray[np.float64]] = field(default_factory=list)
    at_edge: list[NDArray[np.bool_]] = field(default_factory=list)
    status: list[NDArray[np.int8]] = field(default_factory=list)

    def arrays(self) -> dict[str, NDArray[Any]]:
        out: dict[str, NDArray[Any]] = {}
        for name, parts in self.__dict__.items():
            if parts:
                out[name] = np.concatenate(parts)
            else:
                dtype = {"time_ns": np.int64, "status": np.int8, "at_edge": np.bool_}.get(
                    name, np.float64
                )
                out[name] = np.zeros(0, dtype=dtype)
        return out


@dataclass
class RunResult:
    settings: MonitorSettings
    columns: dict[str, NDArray[Any]]
    accepted: Counter[Channel]
    rejected: Counter[tuple[Channel, Rejection]]
    messages: Counter[Channel]
    first_ns: int
    last_ns: int
    diagnostics: int
    diagnostic_levels: Counter[int]
    evaluator: CorrugationModel | TabulatedModel


class Replay:
    """One replay run into an open output folder (see :func:`corrugation_monitor.replay.
    cli.run` for the whole tool)."""

    def __init__(
        self,
        settings: MonitorSettings,
        bags: BagSet,
        csv: TextIO,
        bag: ResultsBag,
        evaluator: CorrugationModel | TabulatedModel,
        *,
        progress: Callable[[int], None] | None = None,
    ) -> None:
        self.settings = settings
        self.bags = bags
        self.csv = csv
        self.bag = bag
        self.monitor = Monitor(settings, evaluator)
        self.tracker = DiagnosticTracker()
        self.progress = progress
        self.columns = Columns()
        self.typestore = bag.typestore
        self.ids = {
            topic: bag.add_topic(topic, "std_msgs/msg/Float64")
            for topic in (WAVELENGTH_TOPIC, FREQUENCY_TOPIC, GROWTH_INDEX_TOPIC)
        }
        bag.add_topic(DIAGNOSTICS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray")
        # carried from batch to batch
        self._predictions = 0
        self._last: tuple[Request | None, Prediction | None, str] = (None, None, "")
        self._prev_valid: tuple[int, float, float] | None = None  # (t, v, distance)
        self._errors: dict[int, str] = {}
        self.diagnostics = 0
        self.diagnostic_levels: Counter[int] = Counter()

    # -- the loop ------------------------------------------------------------------------
    def run(self, chunks: Iterable[InputChunk]) -> RunResult:
        """Evaluate and write the speed rows of ``chunks`` (see stage.input_stage, in this
        process or in the reading one)."""
        self.csv.write(",".join(CSV_COLUMNS) + "\n")
        end: dict[str, Any] | None = None
        for chunk in chunks:
            self._flush(chunk)
            end = chunk.end
            if self.progress is not None:
                self.progress(chunk.messages_read)
        assert end is not None, "the input stage ended without its last chunk"
        messages: Counter[Channel] = Counter(end["accepted"])
        for (ch, _), n in end["rejected"].items():
            messages[ch] += n
        return RunResult(
            self.settings,
            self.columns.arrays(),
            Counter(end["accepted"]),
            Counter(end["rejected"]),
            messages,
            end["first_ns"],
            end["last_ns"],
            self.diagnostics,
            self.diagnostic_levels,
            self.monitor.evaluator,
        )

    # -- one chunk -----------------------------------------------------------------------
    def _evaluate(
        self, speed: NDArray[np.float64], axle: NDArray[np.float64], braking: NDArray[np.float64]
    ) -> tuple[BatchPrediction | None, list[str]]:
        """Monitor.evaluate_states on the chunk's live rows; if that fails, one state at a
        time as the node would, so that one bad state costs only its own prediction (its
        error is kept; its row gets no prediction)."""
        if not speed.size:
            return None, []
        try:
            return self.monitor.evaluate_states(speed, axle, braking), []
        except Exception:
            pass
        errors = [""] * speed.size
        parts: list[BatchPrediction] = []
        for i in range(speed.size):
            try:
                parts.append(
                    self.monitor.evaluate_states(
                        speed[i : i + 1], axle[i : i + 1], braking[i : i + 1]
                    )
                )
            except Exception as exc:
                errors[i] = f"{type(exc).__name__}: {exc}"
        if not parts:
            return None, errors
        merged = {
            name: np.concatenate([getattr(p, name) for p in parts])
            for name in BatchPrediction.__dataclass_fields__
            if name not in ("wheel_inertia_kg_m2", "regime")
        }
        batch = BatchPrediction(
            **merged, wheel_inertia_kg_m2=parts[0].wheel_inertia_kg_m2, regime=parts[0].regime
        )
        return batch, errors

    def _flush(self, chunk: InputChunk) -> None:
        n = len(chunk)
        nan = math.nan
        t = chunk.time_ns
        kind = chunk.kind
        live_rows = np.flatnonzero(kind == LIVE)
        batch, errors = self._evaluate(
            chunk.speed[live_rows], chunk.axle_load[live_rows], chunk.braking[live_rows]
        )
        # where each live row's prediction is in the batch (-1: evaluation failed)
        batch_index = np.full(n, -1, dtype=np.intp)
        if errors:
            ok = np.array([not e for e in errors], dtype=bool)
            batch_index[live_rows[ok]] = np.arange(int(ok.sum()))
            kind = kind.copy()
            kind[live_rows[~ok]] = CODE["error"]
            self._errors.update({int(live_rows[i]): e for i, e in enumerate(errors) if e})
        else:
            batch_index[live_rows] = np.arange(live_rows.size)
        status = np.where(kind == LIVE, 0, kind).astype(np.int8)
        creep = np.full(n, nan)
        wavelength = np.full(n, nan)
        frequency = np.full(n, nan)
        index = np.full(n, nan)
        at_edge = np.zeros(n, dtype=bool)
        ev_rows = np.flatnonzero(batch_index >= 0)
        if batch is not None and ev_rows.size:
            bi = batch_index[ev_rows]
            creep[ev_rows] = batch.creepage[bi]
            wavelength[ev_rows] = batch.critical_wavelength_m[bi]
            frequency[ev_rows] = batch.critical_frequency_hz[bi]
            index[ev_rows] = batch.growth_index[bi]
            at_edge[ev_rows] = batch.at_window_edge[bi]
            status[ev_rows] = np.where(
                batch.sliding[bi],
                CODE["sliding"],
                np.where(batch.grows[bi], CODE["ok"], CODE["no_growth"]),
            )
        speed, braking, axle = chunk.speed, chunk.braking, chunk.axle_load
        valid = status < CODE["rejected_nan"]  # rows with a good speed value
        distance, dx = self._distance(t, speed, valid)
        self.csv.write(
            csv_rows(
                t,
                (distance, speed, braking, creep, axle, wavelength, frequency, index),
                [STATUSES[c] for c in status.tolist()],
            )
        )
        c = self.columns
        for name, arr in (
            ("time_ns", t),
            ("distance", distance),
            ("dx", dx),
            ("speed", speed),
            ("braking", braking),
            ("creepage", creep),
            ("axle_load", axle),
            ("wavelength", wavelength),
            ("frequency", frequency),
            ("growth_index", index),
            ("at_edge", at_edge),
            ("status", status),
        ):
            getattr(c, name).append(arr)
        self._write_bag(chunk, t, status, wavelength, frequency, index, batch, batch_index)
        self._errors = {}

    def _distance(
        self, t: NDArray[np.int64], v: NDArray[np.float64], valid: NDArray[np.bool_]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Distance travelled (trapezoidal integral of the good speed values) at each row,
        and the increment each good row adds."""
        n = t.size
        dx = np.zeros(n)
        distance = np.zeros(n)
        carried = self._prev_valid[2] if self._prev_valid is not None else 0.0
        rows = np.flatnonzero(valid)
        if rows.size:
            vt, vv = t[rows], v[rows]
            pt, pv, pd = (
                self._prev_valid
                if self._prev_valid is not None
                else (int(vt[0]), float(vv[0]), 0.0)
            )
            tt = np.concatenate(([pt], vt))
            vs = np.concatenate(([pv], vv))
            step = 0.5 * (vs[1:] + vs[:-1]) * (np.diff(tt) / NS)
            # one running sum over the whole run, whatever the batches
            cum = np.cumsum(np.concatenate(([pd], step)))[1:]
            dx[rows] = step
            distance[rows] = cum
            self._prev_valid = (int(vt[-1]), float(vv[-1]), float(cum[-1]))
        if rows.size < n:
            # rows without a good speed keep the distance reached before them
            before = np.maximum.accumulate(np.where(valid, np.arange(n), -1))
            distance = np.where(before >= 0, distance[np.maximum(before, 0)], carried)
        return distance, dx

    def _write_bag(
        self,
        chunk: InputChunk,
        t: NDArray[np.int64],
        status: NDArray[np.int8],
        wavelength: NDArray[np.float64],
        frequency: NDArray[np.float64],
        index: NDArray[np.float64],
        batch: BatchPrediction | None,
        batch_index: NDArray[np.intp],
    ) -> None:
        # what the node publishes for each speed message, in its order
        grows = status == CODE["ok"]
        publishes = grows | (status == CODE["no_growth"])
        n_out = np.where(grows, 3, np.where(publishes, 1, 0))
        total = int(n_out.sum())
        ends = np.cumsum(n_out)
        starts = ends - n_out
        ids = np.empty(total, dtype=np.uint16)
        stamps = np.empty(total, dtype=np.int64)
        values = np.empty(total)
        g = np.flatnonzero(grows)
        for k, (topic, src) in enumerate(
            ((WAVELENGTH_TOPIC, wavelength), (FREQUENCY_TOPIC, frequency))
        ):
            ids[starts[g] + k] = self.ids[topic]
            stamps[starts[g] + k] = t[g]
            values[starts[g] + k] = src[g]
        p = np.flatnonzero(publishes)
        last = ends[p] - 1
        ids[last] = self.ids[GROWTH_INDEX_TOPIC]
        stamps[last] = t[p]
        values[last] = index[p]
        # the chunk's outputs in one block, then the diagnostics due in it (readers order
        # messages by time; rosbags and the mcap reader both do)
        self.bag.write_float64(ids, stamps, values)
        request_rows = np.flatnonzero(status < CODE["rejected_nan"])  # rows with a Request
        # predictions (what the node's tracker counts) up to and including each row
        predicted_until = np.cumsum(batch_index >= 0)
        for tick in chunk.ticks:
            local = tick.rows_before - chunk.first_row
            k = int(np.searchsorted(request_rows, local, side="left")) - 1
            if k >= 0:
                row = int(request_rows[k])
                self._last = self._outcome(chunk, row, batch, batch_index)
                predictions = self._predictions + int(predicted_until[row])
            else:
                predictions = self._predictions
            self._report(tick, predictions)
        if request_rows.size:
            self._last = self._outcome(chunk, int(request_rows[-1]), batch, batch_index)
        if predicted_until.size:
            self._predictions += int(predicted_until[-1])

    def _outcome(
        self,
        chunk: InputChunk,
        row: int,
        batch: BatchPrediction | None,
        batch_index: NDArray[np.intp],
    ) -> tuple[Request | None, Prediction | None, str]:
        req = chunk.request(row)
        bi = int(batch_index[row])
        if batch is None or bi < 0:
            return req, None, self._errors.get(row, "")
        return req, batch.row(bi), ""

    def _report(self, tick: Tick, predictions: int) -> None:
        req, pred, error = self._last
        tracker = self.tracker
        tracker.last_request, tracker.last_prediction, tracker.last_error = req, pred, error
        tracker.predictions = predictions
        state = InputState(self.settings, latest=tick.latest, rejected=tick.rejected)
        report = tracker.report(state, tick.stamp_ns)
        s = self.settings
        kv = [
            *report.values,
            ("braking_input", s.braking_input),
            ("evaluation", s.evaluation),
            ("time_source", "bag"),
            ("wrong_type_publishers", "none"),
            ("internal_errors", "0"),
        ]
        self.bag.write(
            DIAGNOSTICS_TOPIC,
            tick.stamp_ns,
            self._diagnostic_array(tick.stamp_ns, report.level, report.message, report, kv),
        )
        self.diagnostics += 1
        self.diagnostic_levels[report.level] += 1

    def _diagnostic_array(
        self, stamp_ns: int, level: int, message: str, report: Any, kv: list[tuple[str, str]]
    ) -> bytes:
        return diagnostic_array_cdr(stamp_ns, level, report.name, message, report.hardware_id, kv)


def diagnostic_array_cdr(
    stamp_ns: int,
    level: int,
    name: str,
    message: str,
    hardware_id: str,
    values: list[tuple[str, str]],
) -> bytes:
    """CDR (little endian) of a diagnostic_msgs/msg/DiagnosticArray with one status, stamped
    ``stamp_ns``: the bytes rosbags' serialize_cdr gives (``test_replay_outputs.py``), built
    directly because the typestore path costs more than a second of input does to read."""
    sec, nanosec = divmod(stamp_ns, NS)
    u32 = _U32
    pad = _PAD

    def string(text: str) -> bytes:
        # strings start 4-aligned here: length (with the NUL), text, NUL, padding
        data = text.encode("utf-8")
        n = len(data) + 1
        return u32(n) + data + pad[n & 3]

    parts = [
        b"\x00\x01\x00\x00",
        struct.pack("<iI", sec, nanosec),
        b"\x01\x00\x00\x00\x00\x00\x00\x00",  # frame_id "" (length 1, NUL, pad)
        u32(1),  # one status
        bytes((level, 0, 0, 0)),  # level, then padding to the name's length
        string(name),
        string(message),
        string(hardware_id),
        u32(len(values)),
    ]
    for key, value in values:
        parts.append(string(key))
        parts.append(string(value))
    out = b"".join(parts)
    if values:  # no padding after the message's last string
        n = len(values[-1][1].encode("utf-8")) + 1
        out = out[: len(out) - (-n % 4)]
    return out


#: NUL and padding after a string of n bytes with its NUL, by n mod 4
_PAD = (b"\x00", b"\x00\x00\x00\x00", b"\x00\x00\x00", b"\x00\x00")
_U32 = struct.Struct("<I").pack


def version_info() -> dict[str, str]:
    return {"tool": "corrugation_monitor replay", "version": __version__}


__all__ = ["Replay", "RunResult", "STATUSES", "CODE", "PREDICTED", "Path", "version_info"]
