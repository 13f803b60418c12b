# mypy: disable-error-code="has-type"
"""The results bag: rosbag2 + MCAP written by rosbags, with a bulk path for Float64 topics.

The replay writes three std_msgs/Float64 messages per speed message; through rosbags'
``Writer.write`` that costs more than reading the input. :class:`ResultsBag` keeps rosbags'
``Writer`` for everything structural (metadata.yaml, header, schemas, channels, summary,
footer) and adds :meth:`ResultsBag.write_float64`, which appends a whole array of Float64
messages to the open chunk at once: the same message records, the same chunk boundaries and
the same message indexes that one ``write`` per message would give, byte for byte
(``test/test_replay_outputs.py`` checks this), built with numpy.

The bulk path relies on the internals of rosbags' MCAP storage (``McapWriter`` and its
helpers, rosbags 0.11). When they are not as expected, :data:`FAST` is false and the same
calls go through ``Writer.write`` one message at a time: slower, same file.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

try:  # rosbags internals; see the module docstring
    from rosbags.rosbag2 import storage_mcap as _mcap

    _BASE: Any = _mcap.McapWriter
    FAST = all(
        hasattr(_mcap, name) for name in ("McapWriter", "PendingChunk", "write_record")
    ) and all(hasattr(_BASE, name) for name in ("write", "close_chunk"))
except ImportError:  # pragma: no cover - a rosbags without MCAP support
    _BASE = object
    FAST = False

FLOAT64 = "std_msgs/msg/Float64"
#: rosbags closes a chunk after the write that takes it past this size
CHUNK_LIMIT = 2**20
#: CDR encapsulation header, little endian
CDR_LE = b"\x00\x01\x00\x00"

#: One MCAP message record holding a CDR std_msgs/Float64: opcode, record length, channel
#: id, sequence, log time, publish time, CDR header, value.
_RECORD = np.dtype(
    [
        ("op", "u1"),
        ("length", "<u8"),
        ("channel", "<u2"),
        ("sequence", "<u4"),
        ("log_time", "<u8"),
        ("publish_time", "<u8"),
        ("cdr", "V4"),
        ("data", "<f8"),
    ]
)
assert _RECORD.itemsize == 43
_RECORD_BODY = _RECORD.itemsize - 9


def float64_cdr(value: float) -> bytes:
    """The CDR bytes of std_msgs/msg/Float64(data=value)."""
    return CDR_LE + np.float64(value).tobytes()


if FAST:

    class _BulkMcapWriter(_BASE):  # type: ignore[misc]
        """rosbags' McapWriter plus write_block; message indexes kept as arrays."""

        def __init__(self, path: Path, compression: CompressionMode) -> None:
            super().__init__(path, compression)
            self._index: dict[int, list[NDArray[np.uint64]]] = defaultdict(list)

        def write(self, connection: Any, timestamp: int, data: bytes | memoryview) -> None:
            # rosbags' write, with the index entry kept in our own structure
            offset = self.chunk.bio.tell()
            self._note(connection.id, np.array([[timestamp, offset]], dtype=np.uint64), 1)
            self.chunk.msgs[connection.id]  # keep rosbags' first-seen channel order
            record = (
                connection.id.to_bytes(2, "little")
                + b"\x00\x00\x00\x00"
                + timestamp.to_bytes(8, "little")
                + timestamp.to_bytes(8, "little")
                + bytes(data)
            )
            self.chunk.bio.write(b"\x05" + len(record).to_bytes(8, "little") + record)
            if self.chunk.bio.tell() > CHUNK_LIMIT:
                self.close_chunk()

        def write_records(self, cid: int, stamps: list[int], datas: list[bytes]) -> None:
            """``write`` of each (stamp, data) on channel ``cid``, in order: the same
            records and chunks, with the index entries noted once per chunk."""
            head = b"\x05"
            channel = cid.to_bytes(2, "little") + b"\x00\x00\x00\x00"
            limit = CHUNK_LIMIT
            entries: list[tuple[int, int]] = []
            for stamp, data in zip(stamps, datas, strict=True):
                bio = self.chunk.bio
                entries.append((stamp, bio.tell()))
                self.chunk.msgs[cid]  # keep rosbags' first-seen channel order
                time = stamp.to_bytes(8, "little")
                bio.write(head + (22 + len(data)).to_bytes(8, "little") + channel + time + time)
                bio.write(data)
                if bio.tell() > limit:
                    self._note(cid, np.array(entries, dtype=np.uint64), len(entries))
                    entries = []
                    self.close_chunk()
            if entries:
                self._note(cid, np.array(entries, dtype=np.uint64), len(entries))

        def _note(self, cid: int, entries: NDArray[np.uint64], count: int) -> None:
            first, last = int(entries[:, 0].min()), int(entries[:, 0].max())
            self.message_start_time = min(first, self.message_start_time)
            self.message_end_time = max(last, self.message_end_time)
            self.channel_stats[cid] += count
            self.chunk.message_start_time = min(first, self.chunk.message_start_time)
            self.chunk.message_end_time = max(last, self.chunk.message_end_time)
            self._index[cid].append(entries)

        def write_block(
            self, channels: NDArray[Any], stamps: NDArray[Any], values: NDArray[Any]
        ) -> None:
            """Append Float64 messages (channel ids, log times, values; in write order)."""
            n = len(stamps)
            start = 0
            while start < n:
                room = CHUNK_LIMIT - self.chunk.bio.tell()
                # the record that takes the chunk past the limit is the last one in it
                fit = max(1, room // _RECORD.itemsize + 1)
                stop = min(n, start + fit)
                block = np.zeros(stop - start, dtype=_RECORD)
                block["op"] = 0x05
                block["length"] = _RECORD_BODY
                block["channel"] = channels[start:stop]
                block["log_time"] = stamps[start:stop]
                block["publish_time"] = stamps[start:stop]
                block["cdr"] = np.frombuffer(CDR_LE, dtype="V4")[0]
                block["data"] = values[start:stop]
                base = self.chunk.bio.tell()
                offsets = base + _RECORD.itemsize * np.arange(stop - start, dtype=np.uint64)
                chans = block["channel"]
                for cid in dict.fromkeys(chans.tolist()):  # first-seen order, as rosbags
                    mask = chans == cid
                    self.chunk.msgs[cid]
                    entries = np.stack((block["log_time"][mask], offsets[mask]), axis=1).astype(
                        np.uint64
                    )
                    self._note(cid, entries, int(mask.sum()))
                self.chunk.bio.write(block.tobytes())
                if self.chunk.bio.tell() > CHUNK_LIMIT:
                    self.close_chunk()
                start = stop

        def close_chunk(self) -> None:
            # rosbags' close_chunk with the message indexes written from arrays
            from io import BytesIO

            w64, w32, w16, wstr, wrec = (
                _mcap.write_uint64,
                _mcap.write_uint32,
                _mcap.write_uint16,
                _mcap.write_string,
                _mcap.write_record,
            )
            chunk = self.chunk
            rec = BytesIO()
            w64(rec, chunk.message_start_time)
            w64(rec, chunk.message_end_time)
            w64(rec, chunk.bio.tell())
            w32(rec, 0)
            compressed = self.compressor(chunk.bio.getvalue())
            wstr(rec, self.compression)
            w64(rec, len(compressed))
            rec.write(compressed)
            chunk_start = self.bio.tell()
            wrec(self.bio, 0x06, rec)
            chunk_end = self.bio.tell()
            offsets: list[tuple[int, int]] = []
            for cid in chunk.msgs:
                entries = np.concatenate(self._index.get(cid, [])).astype("<u8")
                offsets.append((cid, self.bio.tell()))
                rec = BytesIO()
                w16(rec, cid)
                w32(rec, len(entries) * 16)
                rec.write(entries.tobytes())
                wrec(self.bio, 0x07, rec)
            rec = BytesIO()
            w64(rec, chunk.message_start_time)
            w64(rec, chunk.message_end_time)
            w64(rec, chunk_start)
            w64(rec, chunk_end - chunk_start)
            w32(rec, len(offsets) * 10)
            for cid, offset in offsets:
                w16(rec, cid)
                w64(rec, offset)
            w64(rec, self.bio.tell() - chunk_end)
            wstr(rec, self.compression)
            w64(rec, len(compressed))
            w64(rec, chunk.bio.tell())
            self.chunks.append(rec)
            self.chunk = _mcap.PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
            self._index = defaultdict(list)

    class _BulkWriter(Writer):
        STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _BulkMcapWriter}


class ResultsBag:
    """A rosbag2 MCAP bag (zstd-compressed chunks) for the replay's outputs.

    ``fast=False`` writes every message through ``Writer.write`` (the reference the bulk path
    is tested against).
    """

    def __init__(self, path: Path, *, fast: bool = FAST, compress: bool = True) -> None:
        self.fast = fast and FAST
        cls = _BulkWriter if self.fast else Writer
        self.writer = cls(path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:
            self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.connections: dict[str, Any] = {}

    def __enter__(self) -> ResultsBag:
        self.writer.open()
        return self

    def __exit__(self, exc_type: object, *rest: object) -> None:
        if exc_type is None:
            self.writer.close()
        else:
            self.writer.abort()

    def add_topic(self, topic: str, msgtype: str) -> int:
        """Register a topic; returns its connection id."""
        conn = self.writer.add_connection(topic, msgtype, typestore=self.typestore)
        self.connections[topic] = conn
        return int(conn.id)

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        self.writer.write(self.connections[topic], stamp_ns, data)

    def write_many(self, topic: str, stamps: list[int], datas: list[bytes]) -> None:
        """``write`` of each (stamp, data) on ``topic``, in order (the same file)."""
        if not stamps:
            return
        conn = self.connections[topic]
        if not self.fast:
            for stamp, data in zip(stamps, datas, strict=True):
                self.writer.write(conn, stamp, data)
            return
        self.writer.storage.write_records(conn.id, stamps, datas)  # type: ignore[union-attr]
        self.writer.counts[conn.id] += len(stamps)
        self.writer.min_timestamp = min(self.writer.min_timestamp, min(stamps))
        self.writer.max_timestamp = max(self.writer.max_timestamp, max(stamps))

    def write_float64(
        self, channel_ids: NDArray[Any], stamps: NDArray[Any], values: NDArray[Any]
    ) -> None:
        """Float64 messages: connection id, log time (ns) and value of each, in write order."""
        if not len(stamps):
            return
        if self.fast:
            self.writer.storage.write_block(channel_ids, stamps, values)  # type: ignore[union-attr]
            counts = np.bincount(channel_ids)
            for conn in self.writer.connections:
                if conn.id < counts.size:
                    self.writer.counts[conn.id] += int(counts[conn.id])
            self.writer.min_timestamp = min(self.writer.min_timestamp, int(stamps.min()))
            self.writer.max_timestamp = max(self.writer.max_timestamp, int(stamps.max()))
            return
        by_id = {c.id: c for c in self.writer.connections}
        for cid, stamp, value in zip(
            channel_ids.tolist(), stamps.tolist(), values.tolist(), strict=True
        ):
            self.writer.write(by_id[cid], stamp, float64_cdr(value))
