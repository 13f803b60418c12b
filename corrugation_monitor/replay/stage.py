"""The input stage of the replay: every message through the node's input logic, in order.

Each (channel, log time, value) goes to :meth:`Monitor.on_value` with the log time as its
stamp, exactly as the node's callbacks do. What comes out of the speed messages (a
:class:`Request`, or the :class:`Rejection` of the value) is handed on as columns, in
chunks (:class:`InputChunk`), with the input state at each diagnostics tick. The stage runs
in the replaying process, or beside it in the reading process (reader.read_ahead), so that
reading and input logic take one core and evaluation and outputs another; the chunks are
the same either way.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from operator import attrgetter
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..inputs import NS, Channel, InputState, Latest, Monitor, Rejection, Request, Withheld
from ..settings import MonitorSettings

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
#: kind of a speed row whose request is to be evaluated (not a status)
LIVE = -1
WITHHELD = {w: CODE[w.value] for w in Withheld if w.value in CODE}
REJECTED = {r: CODE[f"rejected_{r.value}"] for r in Rejection}
CODE_WITHHELD = {code: w for w, code in WITHHELD.items()}


@dataclass
class Tick:
    """A diagnostics report due at ``stamp_ns``: the input state then."""

    stamp_ns: int
    latest: dict[Channel, Latest]
    rejected: Counter[tuple[Channel, Rejection]]
    #: speed rows (of the whole run) before it
    rows_before: int


@dataclass
class InputChunk:
    """The speed rows of a stretch of the run, as columns (NaN where not set)."""

    first_row: int
    time_ns: NDArray[np.int64]
    #: LIVE, or the status code of a withheld or refused row
    kind: NDArray[np.int8]
    speed: NDArray[np.float64]
    axle_load: NDArray[np.float64]
    braking: NDArray[np.float64]
    axle_load_nominal: NDArray[np.bool_]
    braking_nominal: NDArray[np.bool_]
    axle_load_age: NDArray[np.float64]
    braking_age: NDArray[np.float64]
    #: row -> detail text of the withheld rows
    details: dict[int, str]
    ticks: list[Tick]
    #: input messages read up to the end of this chunk (for a progress bar)
    messages_read: int = 0
    #: set on the last chunk: the input state's counters and the run's message span
    end: dict[str, Any] | None = None

    def __len__(self) -> int:
        return int(self.time_ns.size)

    def request(self, row: int) -> Request:
        """The Request of a (non-refused) row, as the input logic made it."""
        kind = int(self.kind[row])
        withheld = CODE_WITHHELD.get(kind) if kind != LIVE else None
        return Request(
            int(self.time_ns[row]),
            float(self.speed[row]),
            float(self.axle_load[row]),
            float(self.braking[row]),
            bool(self.axle_load_nominal[row]),
            bool(self.braking_nominal[row]),
            float(self.axle_load_age[row]),
            float(self.braking_age[row]),
            withheld,
            self.details.get(row, ""),
        )


class _NoEvaluator:
    """The input stage never evaluates (on_value does not use the evaluator)."""

    def __getattr__(self, name: str) -> Any:
        raise RuntimeError("the input stage does not evaluate")


@dataclass
class _Collect:
    outcomes: list[Any] = field(default_factory=list)
    stamps: list[int] = field(default_factory=list)
    ticks: list[Tick] = field(default_factory=list)


def _chunk(first_row: int, c: _Collect, read: int, end: dict[str, Any] | None) -> InputChunk:
    outcomes = c.outcomes
    n = len(outcomes)
    nan = math.nan
    is_req = [o.__class__ is Request for o in outcomes]
    rows = [i for i, r in enumerate(is_req) if r]
    reqs: list[Request] = [outcomes[i] for i in rows]
    kind = np.full(n, LIVE, dtype=np.int8)
    if len(rows) < n:
        for i, r in enumerate(is_req):
            if not r:
                kind[i] = REJECTED[outcomes[i]]
    details: dict[int, str] = {}
    for i, req in zip(rows, reqs, strict=True):
        if req.withheld is not None:
            kind[i] = WITHHELD[req.withheld]
            if req.detail:
                details[i] = req.detail

    def column(name: str, fill: float = nan, dtype: Any = np.float64) -> NDArray[Any]:
        out = np.full(n, fill, dtype=dtype)
        if rows:
            out[rows] = np.fromiter(map(attrgetter(name), reqs), dtype, len(reqs))
        return out

    return InputChunk(
        first_row,
        np.array(c.stamps, dtype=np.int64),
        kind,
        column("speed"),
        column("axle_load"),
        column("braking"),
        column("axle_load_nominal", False, np.bool_),
        column("braking_nominal", False, np.bool_),
        column("axle_load_age"),
        column("braking_age"),
        details,
        c.ticks,
        read,
        end,
    )


def _read(state: InputState) -> int:
    """Messages taken by the input state so far (each is accepted or refused)."""
    return sum(state.accepted.values()) + sum(state.rejected.values())


def input_stage(
    values: Iterable[tuple[Channel, int, float]],
    settings: MonitorSettings,
    *,
    chunk_rows: int = 50_000,
) -> Iterator[InputChunk]:
    """Chunks of speed rows of ``values`` (channel, log time ns, value; in time order)."""
    monitor = Monitor(settings, _NoEvaluator())  # type: ignore[arg-type]
    state = monitor.state
    on_value = monitor.on_value
    speed = Channel.SPEED
    period = max(1, round(NS / settings.diagnostics_rate))
    c = _Collect()
    outcomes, stamps = c.outcomes, c.stamps
    rows_done = 0
    next_tick = -1
    first_ns = last_ns = -1
    for channel, stamp, value in values:
        if stamp >= next_tick:
            if next_tick < 0:
                first_ns = next_tick = stamp
            while next_tick <= stamp:
                c.ticks.append(
                    Tick(
                        next_tick,
                        dict(state.latest),
                        Counter(state.rejected),
                        rows_done + len(outcomes),
                    )
                )
                next_tick += period
        outcome = on_value(channel, value, stamp)
        if channel is speed:
            outcomes.append(outcome)
            stamps.append(stamp)
            if len(outcomes) >= chunk_rows:
                yield _chunk(rows_done, c, _read(state), None)
                rows_done += len(outcomes)
                c = _Collect()
                outcomes, stamps = c.outcomes, c.stamps
        last_ns = stamp
    count = _read(state)
    end = {
        "accepted": Counter(state.accepted),
        "rejected": Counter(state.rejected),
        "first_ns": first_ns,
        "last_ns": last_ns,
        "count": count,
    }
    yield _chunk(rows_done, c, count, end)
