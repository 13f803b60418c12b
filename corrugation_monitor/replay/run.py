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
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from .. import __version__
from ..diagnostics import DiagnosticTracker
from ..inputs import NS, Channel, Evaluated, InputState, Monitor, Rejection, Request
from ..model.system import BatchPrediction, CorrugationModel, Prediction
from ..model.table import TabulatedModel
from ..settings import MonitorSettings
from .bagwriter import ResultsBag
from .outputs import CSV_COLUMNS, csv_rows
from .reader import BagSet

WAVELENGTH_TOPIC = "/corrugation/critical_wavelength"
FREQUENCY_TOPIC = "/corrugation/critical_frequency"
GROWTH_INDEX_TOPIC = "/corrugation/growth_index"
DIAGNOSTICS_TOPIC = "/diagnostics"

#: status column values, in the order of their codes
STATUSES = (
    "ok",
    "no_growth",
    "sliding",
    "standstill",
    "no_axle_load",
    "stale_axle_load",
    "no_braking",
    "stale_braking",
    "error",
) + tuple(f"rejected_{r.value}" for r in Rejection)
CODE = {name: i for i, name in enumerate(STATUSES)}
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
class _Tick:
    """A diagnostics report due at ``stamp_ns``: the input state then."""

    stamp_ns: int
    latest: dict[Channel, Any]
    rejected: Counter[tuple[Channel, Rejection]]
    #: speed outcomes (CSV rows) before it
    rows_before: int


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
        batch_size: int = 50_000,
        progress: Callable[[int], None] | None = None,
    ) -> None:
        self.settings = settings
        self.bags = bags
        self.csv = csv
        self.bag = bag
        self.monitor = Monitor(settings, evaluator)
        self.tracker = DiagnosticTracker()
        self.batch_size = batch_size
        self.progress = progress
        self.columns = Columns()
        self.typestore = bag.typestore
        self.ids = {
            topic: bag.add_topic(topic, "std_msgs/msg/Float64")
            for topic in (WAVELENGTH_TOPIC, FREQUENCY_TOPIC, GROWTH_INDEX_TOPIC)
        }
        bag.add_topic(DIAGNOSTICS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray")
        self.period_ns = max(1, round(NS / settings.diagnostics_rate))
        # carried from batch to batch
        self._rows_done = 0
        self._predictions = 0
        self._last: tuple[Request | None, Prediction | None, str] = (None, None, "")
        self._prev_valid: tuple[int, float, float] | None = None  # (t, v, distance)
        self._ticks: list[_Tick] = []
        self.diagnostics = 0
        self.diagnostic_levels: Counter[int] = Counter()

    # -- the loop ------------------------------------------------------------------------
    def run(self, values: Iterator[tuple[Channel, int, float]]) -> RunResult:
        """Replay ``values`` ((channel, log time ns, value), in time order; see
        reader.decoded and reader.read_ahead)."""
        self.csv.write(",".join(CSV_COLUMNS) + "\n")
        on_value = self.monitor.on_value
        speed = Channel.SPEED
        request_cls = Request
        outcomes: list[Request | Rejection] = []
        stamps: list[int] = []
        messages: Counter[Channel] = Counter()
        first_ns = last_ns = -1
        next_tick = -1
        progress = self.progress
        count = 0
        for count, (channel, stamp, value) in enumerate(values, 1):  # noqa: B007
            if stamp >= next_tick:
                if next_tick < 0:
                    first_ns = next_tick = stamp
                while next_tick <= stamp:
                    self._tick(next_tick, len(outcomes))
                    next_tick += self.period_ns
            outcome = on_value(channel, value, stamp)
            if channel is speed:
                outcomes.append(outcome)  # type: ignore[arg-type]
                stamps.append(stamp)
                if len(outcomes) >= self.batch_size:
                    self._flush(outcomes, stamps, request_cls)
                    outcomes, stamps = [], []
            if progress is not None and not count & 8191:
                progress(count)
            last_ns = stamp
        self._flush(outcomes, stamps, request_cls)
        if progress is not None:
            progress(count)
        state = self.monitor.state
        total = Counter(state.accepted)
        for (ch, _), n in state.rejected.items():
            total[ch] += n
        messages.update(total)
        return RunResult(
            self.settings,
            self.columns.arrays(),
            Counter(state.accepted),
            Counter(state.rejected),
            messages,
            first_ns,
            last_ns,
            self.diagnostics,
            self.diagnostic_levels,
            self.monitor.evaluator,
        )

    def _tick(self, stamp_ns: int, pending_rows: int) -> None:
        state = self.monitor.state
        self._ticks.append(
            _Tick(
                stamp_ns,
                dict(state.latest),
                Counter(state.rejected),
                self._rows_done + pending_rows,
            )
        )

    # -- one batch -----------------------------------------------------------------------
    def _evaluate(self, requests: list[Request]) -> tuple[Evaluated, list[str]]:
        """Monitor.evaluate on the batch; if it fails, one at a time as the node would, so
        that one bad state costs only its own prediction (its error is kept)."""
        try:
            return self.monitor.evaluate(requests), []
        except Exception:
            pass
        errors = [""] * len(requests)
        parts: list[BatchPrediction] = []
        index = np.full(len(requests), -1, dtype=np.intp)
        for i, r in enumerate(requests):
            try:
                ev = self.monitor.evaluate([r])
            except Exception as exc:
                errors[i] = f"{type(exc).__name__}: {exc}"
                continue
            if ev.batch is not None:
                index[i] = sum(len(p) for p in parts)
                parts.append(ev.batch)
        if not parts:
            return Evaluated(requests, None, index), errors
        merged = {
            name: np.concatenate([getattr(p, name) for p in parts])
            for name in BatchPrediction.__dataclass_fields__
            if name not in ("wheel_inertia_kg_m2", "regime")
        }
        batch = BatchPrediction(
            **merged, wheel_inertia_kg_m2=parts[0].wheel_inertia_kg_m2, regime=parts[0].regime
        )
        return Evaluated(requests, batch, index), errors

    def _flush(self, outcomes: list[Any], stamps: list[int], request_cls: type) -> None:
        n = len(outcomes)
        nan = math.nan
        t = np.array(stamps, dtype=np.int64)
        is_req = np.fromiter((o.__class__ is request_cls for o in outcomes), bool, n)
        req_rows = np.flatnonzero(is_req)
        requests: list[Request] = [outcomes[i] for i in req_rows.tolist()]
        speed = np.full(n, nan)
        braking = np.full(n, nan)
        axle = np.full(n, nan)
        status = np.empty(n, dtype=np.int8)
        for i in np.flatnonzero(~is_req).tolist():
            status[i] = CODE[f"rejected_{outcomes[i].value}"]
        speed[req_rows] = [r.speed for r in requests]
        braking[req_rows] = [r.braking for r in requests]
        axle[req_rows] = [r.axle_load for r in requests]
        withheld = [r.withheld for r in requests]
        ev, errors = self._evaluate(requests) if requests else (None, [])
        creep = np.full(n, nan)
        wavelength = np.full(n, nan)
        frequency = np.full(n, nan)
        index = np.full(n, nan)
        at_edge = np.zeros(n, dtype=bool)
        ev_rows = np.zeros(0, dtype=np.intp)
        batch = ev.batch if ev is not None else None
        if ev is not None:
            for k, w in enumerate(withheld):
                if w is not None:
                    status[req_rows[k]] = CODE[w.value]
                elif errors and errors[k]:
                    status[req_rows[k]] = CODE["error"]
            live = ev.index >= 0
            ev_rows = req_rows[live]
            if batch is not None:
                bi = ev.index[live]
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
        distance, dx = self._distance(t, speed, is_req)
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
        self._write_bag(t, status, wavelength, frequency, index, requests, ev, batch, errors)
        self._rows_done += n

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
        t: NDArray[np.int64],
        status: NDArray[np.int8],
        wavelength: NDArray[np.float64],
        frequency: NDArray[np.float64],
        index: NDArray[np.float64],
        requests: list[Request],
        ev: Evaluated | None,
        batch: BatchPrediction | None,
        errors: list[str],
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
        # the batch's outputs in one block, then the diagnostics due in it (readers order
        # messages by time; rosbags and the mcap reader both do)
        self.bag.write_float64(ids, stamps, values)
        row_of_request = np.flatnonzero(status < CODE["rejected_nan"])  # rows with a Request
        # predictions (what the node's tracker counts) up to and including each request
        live = ev.index >= 0 if ev is not None else np.zeros(len(requests), dtype=bool)
        if errors:
            live &= np.array([not e for e in errors], dtype=bool)
        predicted_until = np.cumsum(live)
        for tick in self._ticks:
            self._report(tick, requests, ev, batch, errors, row_of_request, predicted_until)
        self._ticks = []
        # carry the last outcome for ticks after this batch
        if requests:
            self._last = self._outcome(len(requests) - 1, requests, ev, batch, errors)
            self._predictions += int(predicted_until[-1])

    def _outcome(
        self,
        k: int,
        requests: list[Request],
        ev: Evaluated | None,
        batch: BatchPrediction | None,
        errors: list[str],
    ) -> tuple[Request | None, Prediction | None, str]:
        req = requests[k]
        if ev is None or batch is None or ev.index[k] < 0:
            return req, None, errors[k] if errors else ""
        return req, batch.row(int(ev.index[k])), ""

    def _report(
        self,
        tick: _Tick,
        requests: list[Request],
        ev: Evaluated | None,
        batch: BatchPrediction | None,
        errors: list[str],
        row_of_request: NDArray[np.intp],
        predicted_until: NDArray[np.intp],
    ) -> None:
        # the last speed Request before the tick, and how many predictions until then
        local_rows = tick.rows_before - self._rows_done
        k = int(np.searchsorted(row_of_request, local_rows, side="left")) - 1
        if k >= 0:
            req, pred, error = self._outcome(k, requests, ev, batch, errors)
            predictions = self._predictions + int(predicted_until[k])
        else:
            req, pred, error = self._last
            predictions = self._predictions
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
