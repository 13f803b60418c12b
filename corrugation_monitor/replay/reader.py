"""Open recorded runs with rosbags, check their topics, and stream the inputs in time order.

Accepted inputs: rosbag2 directories (sqlite3 or MCAP storage, with ``metadata.yaml``) and
standalone ``.mcap`` or ``.db3`` files. Several inputs are merged in time order; messages with
equal time stamps keep the order of the inputs on the command line, then the order within
their bag, so a replay is deterministic.

Every way an input can be unusable ends in one :class:`ReplayError` with a message that says
what and where (and, for a missing topic or a wrong type, which topics the bag has).
"""

from __future__ import annotations

import heapq
import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import Connection
from rosbags.typesys import Stores, get_typestore

from ..inputs import Channel

INPUT_TYPE = "std_msgs/msg/Float64"

#: Default topic of each input channel: the node's relative names, recorded in the root
#: namespace.
DEFAULT_TOPICS = {
    Channel.SPEED: "/speed",
    Channel.BRAKING: "/braking",
    Channel.AXLE_LOAD: "/axle_load",
}


class ReplayError(Exception):
    """Bad input (bag, topic, type, parameter file, output folder): one clear message."""


@dataclass(frozen=True)
class TopicInfo:
    name: str
    msgtype: str
    count: int


@dataclass(frozen=True)
class InputBag:
    """One opened input and what it holds."""

    path: Path
    topics: tuple[TopicInfo, ...]
    start_ns: int
    end_ns: int


def _normalise(topic: str) -> str:
    return topic if topic.startswith("/") else "/" + topic


def _describe_topics(topics: Sequence[TopicInfo]) -> str:
    if not topics:
        return "the bag has no topics"
    return "the bag has: " + ", ".join(f"{t.name} [{t.msgtype}]" for t in topics)


def _rosbags_message(exc: BaseException) -> str:
    text = " ".join(str(x) for x in exc.args) if exc.args else ""
    return " ".join((text or type(exc).__name__).split())


# Float64 in CDR: 4-byte encapsulation header (0x00 0x01 little endian, 0x00 0x00 big
# endian), then the 8-byte double (aligned at 0 of the payload).
_LE = struct.Struct("<d").unpack_from
_BE = struct.Struct(">d").unpack_from


def decode_float64(raw: bytes | memoryview) -> float:
    """``std_msgs/msg/Float64.data`` from its CDR bytes (what rosbags' deserialize_cdr gives,
    without building a message object); ValueError if the bytes are not such a message."""
    if len(raw) < 12 or raw[0] != 0:
        raise ValueError(f"not a CDR std_msgs/msg/Float64 ({len(raw)} bytes)")
    kind = raw[1]
    if kind == 1:
        return float(_LE(raw, 4)[0])
    if kind == 0:
        return float(_BE(raw, 4)[0])
    raise ValueError(f"unsupported CDR encapsulation {bytes(raw[:2]).hex()}")


class BagSet:
    """The input bags, opened; use as a context manager.

    ``topics`` maps each channel to the topic it is read from.
    """

    def __init__(self, paths: Sequence[Path], topics: dict[Channel, str]) -> None:
        if not paths:
            raise ReplayError("no input bag given")
        self.paths = [Path(p) for p in paths]
        self.topics = {ch: _normalise(t) for ch, t in topics.items()}
        self._readers: list[AnyReader] = []
        self._on_close: list[Any] = []
        self.bags: list[InputBag] = []
        #: per reader: the connections to read and the channel of each connection id
        self._selected: list[tuple[list[Connection], dict[int, Channel]]] = []

    def __enter__(self) -> BagSet:
        try:
            self._open()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def on_close(self, callback: Any) -> None:
        """Call ``callback()`` when the bags are closed (helpers that read them)."""
        self._on_close.append(callback)

    def close(self) -> None:
        callbacks, self._on_close = self._on_close, []
        for callback in callbacks:
            callback()
        readers, self._readers = self._readers, []
        for reader in readers:
            try:
                reader.close()
            except Exception:  # noqa: S110 - closing a half-opened reader after an error
                pass

    def _open(self) -> None:
        typestore = get_typestore(Stores.ROS2_JAZZY)
        for path in self.paths:
            reader = self._open_one(path, typestore)
            self._readers.append(reader)
            infos = tuple(
                TopicInfo(name, info.msgtype or "(several types)", info.msgcount)
                for name, info in sorted(reader.topics.items())
            )
            selected: list[Connection] = []
            channel_of: dict[int, Channel] = {}
            for channel, topic in self.topics.items():
                conns = [c for c in reader.connections if c.topic == topic]
                if not conns:
                    continue
                wrong = sorted({c.msgtype for c in conns if c.msgtype != INPUT_TYPE})
                if wrong:
                    raise ReplayError(
                        f"{path}: topic {topic} ({channel.value}) has type {', '.join(wrong)}, "
                        f"expected {INPUT_TYPE}; {_describe_topics(infos)}"
                    )
                for conn in conns:
                    selected.append(conn)
                    channel_of[conn.id] = channel
            self._selected.append((selected, channel_of))
            try:
                start, end = reader.start_time, reader.end_time
            except Exception:  # an empty bag has no start time in some storages
                start, end = 0, 0
            self.bags.append(InputBag(path, infos, start, end))
        for channel, topic in self.topics.items():
            if not any(channel in channel_of.values() for _, channel_of in self._selected):
                where = self.paths[0] if len(self.paths) == 1 else "the input bags"
                listing = "; ".join(
                    f"{bag.path.name}: " + _describe_topics(bag.topics) for bag in self.bags
                )
                raise ReplayError(
                    f"{where}: no topic {topic} ({channel.value}; choose another with "
                    f"--{channel.value.replace('_', '-')}-topic); {listing}"
                )

    @staticmethod
    def _open_one(path: Path, typestore: object) -> AnyReader:
        if not path.exists():
            raise ReplayError(f"{path}: no such file or directory")
        if path.is_dir() and not (path / "metadata.yaml").is_file():
            raise ReplayError(f"{path}: not a rosbag2 directory (no metadata.yaml)")
        if path.is_file() and path.suffix not in (".mcap", ".db3"):
            raise ReplayError(
                f"{path}: not a bag: expected a rosbag2 directory or a .mcap or .db3 file"
            )
        try:
            reader = AnyReader([path], default_typestore=typestore)  # type: ignore[arg-type]
            reader.open()
        except ReplayError:
            raise
        except (AnyReaderError, Exception) as exc:  # rosbags raises many kinds on bad files
            raise ReplayError(
                f"{path}: cannot read the bag (truncated or corrupt?): {_rosbags_message(exc)}"
            ) from None
        return reader

    @property
    def message_count(self) -> int:
        """Input messages on the selected topics (from the bags' indexes)."""
        return sum(c.msgcount for selected, _ in self._selected for c in selected)

    @property
    def start_ns(self) -> int:
        starts = [b.start_ns for b in self.bags if b.end_ns > 0]
        return min(starts) if starts else 0

    def messages(
        self, start_ns: int | None = None, stop_ns: int | None = None
    ) -> Iterator[tuple[Channel, int, bytes]]:
        """(channel, log time ns, CDR bytes) of every input message, in time order.

        A bag that turns out to be corrupt while reading raises ReplayError.
        """
        streams = [
            self._stream(reader, selected, channel_of, path, start_ns, stop_ns)
            for reader, (selected, channel_of), path in zip(
                self._readers, self._selected, self.paths, strict=True
            )
            if selected
        ]
        if len(streams) == 1:
            return streams[0]
        # heapq.merge is stable: equal stamps keep the command line's order of the bags
        return heapq.merge(*streams, key=lambda m: m[1])

    @staticmethod
    def _stream(
        reader: AnyReader,
        selected: list[Connection],
        channel_of: dict[int, Channel],
        path: Path,
        start_ns: int | None,
        stop_ns: int | None,
    ) -> Iterator[tuple[Channel, int, bytes]]:
        try:
            for conn, stamp, raw in reader.messages(selected, start=start_ns, stop=stop_ns):
                yield channel_of[conn.id], stamp, raw
        except ReplayError:
            raise
        except Exception as exc:
            raise ReplayError(
                f"{path}: the bag is corrupt or truncated: {_rosbags_message(exc)}"
            ) from None


# -- decoded values, in this process or read ahead by a helper process -------------------------


def _bad_payload(channel: Channel, stamp: int, raw: bytes) -> ReplayError:
    try:
        decode_float64(raw)
        detail = "unreadable payload"
    except ValueError as exc:
        detail = str(exc)
    return ReplayError(
        f"message on the {channel.value} topic at {stamp} ns: {detail} (corrupt bag?)"
    )


def decoded(
    bags: BagSet, start_ns: int | None, stop_ns: int | None
) -> Iterator[tuple[Channel, int, float]]:
    """(channel, log time ns, value) of every input message, in time order."""
    le = _LE
    live = [i for i, (selected, _) in enumerate(bags._selected) if selected]
    if len(live) != 1:  # several bags: merged by BagSet.messages
        for channel, stamp, raw in bags.messages(start_ns, stop_ns):
            if raw[1] == 1 and not raw[0] and len(raw) >= 12:
                yield channel, stamp, le(raw, 4)[0]
            elif raw[1] == 0 and not raw[0] and len(raw) >= 12:
                yield channel, stamp, decode_float64(raw)
            else:
                raise _bad_payload(channel, stamp, raw)
        return
    # one bag: straight from rosbags, one generator less per message
    k = live[0]
    selected, channel_of = bags._selected[k]
    reader = bags._readers[k]
    try:
        for conn, stamp, raw in reader.messages(selected, start=start_ns, stop=stop_ns):
            channel = channel_of[conn.id]
            if raw[1] == 1 and not raw[0] and len(raw) >= 12:
                yield channel, stamp, le(raw, 4)[0]
            elif raw[1] == 0 and not raw[0] and len(raw) >= 12:
                yield channel, stamp, decode_float64(raw)
            else:
                raise _bad_payload(channel, stamp, raw)
    except (ReplayError, GeneratorExit):
        raise
    except Exception as exc:
        raise ReplayError(
            f"{bags.paths[k]}: the bag is corrupt or truncated: {_rosbags_message(exc)}"
        ) from None


def read_ahead_main(argv: Sequence[str] | None = None) -> int:
    """The reading process (``python -m corrugation_monitor.replay.readahead JSON``): reads
    and decodes the bags and runs the input stage, writing its chunks to stdout (pickled),
    then an end or an error record."""
    import json
    import pickle
    import sys

    from ..settings import MonitorSettings, load_params_file
    from .stage import input_stage

    spec = json.loads((argv if argv is not None else sys.argv[1:])[0])
    paths = [Path(p) for p in spec["paths"]]
    topics = {Channel(k): v for k, v in spec["topics"].items()}
    out = sys.stdout.buffer
    try:
        try:
            settings = MonitorSettings.from_parameters(load_params_file(Path(spec["params_file"])))
            with BagSet(paths, topics) as bags:
                values = decoded(bags, spec["start"], spec["stop"])
                for chunk in input_stage(values, settings, chunk_rows=spec["chunk_rows"]):
                    pickle.dump(("chunk", chunk), out, protocol=5)
        except ReplayError as exc:
            pickle.dump(("error", str(exc)), out, protocol=5)
            return 0
        except Exception as exc:  # reported to the replaying process
            pickle.dump(("error", f"reading failed: {type(exc).__name__}: {exc}"), out)
            return 0
        pickle.dump(("end", ""), out, protocol=5)
        out.flush()
    except (BrokenPipeError, KeyboardInterrupt):
        pass
    return 0


class read_ahead:  # noqa: N801 - used like the generator function it replaced
    """The input stage's chunks (stage.input_stage over :func:`decoded`), computed by a
    helper process (a second interpreter running :func:`read_ahead_main`), so that reading
    the bag and the per-message input logic (pure Python, rosbags and the node's code) run
    on one core while the evaluation and the outputs run on another. The same chunks as in
    this process, in the same order. The process starts at once (it can read while this one
    builds the evaluator); iterate to get the chunks; ``close()`` ends it."""

    def __init__(
        self,
        bags: BagSet,
        params_file: Path,
        start_ns: int | None,
        stop_ns: int | None,
        chunk_rows: int = 50_000,
    ) -> None:
        import json
        import os
        import subprocess
        import sys

        root = str(Path(__file__).resolve().parent.parent.parent)
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH", "")) if p)
        spec = json.dumps(
            {
                "paths": [str(p) for p in bags.paths],
                "topics": {ch.value: t for ch, t in bags.topics.items()},
                "start": start_ns,
                "stop": stop_ns,
                "params_file": str(params_file),
                "chunk_rows": chunk_rows,
            }
        )
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "corrugation_monitor.replay.readahead", spec],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            env=env,
        )

    def __iter__(self) -> Iterator[Any]:
        import pickle

        stream = self.proc.stdout
        assert stream is not None
        try:
            while True:
                try:
                    kind, payload = pickle.load(stream)
                except (EOFError, pickle.UnpicklingError):
                    raise ReplayError("the reading process ended unexpectedly") from None
                if kind == "chunk":
                    yield payload
                elif kind == "error":
                    raise ReplayError(payload)
                else:
                    return
        finally:
            self.close()

    def close(self) -> None:
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        if self.proc.poll() is None:
            self.proc.terminate()
        self.proc.wait(10)
