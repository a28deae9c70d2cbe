"""A chunked, indexed MCAP writer whose file is a complete MCAP after every flush.

The usual MCAP writer leaves a file without its summary and footer until it is finished,
so a process that is killed (SIGKILL, power loss of the process, an OOM kill) leaves a file
that indexed readers (``mcap``'s :func:`~mcap.reader.make_reader`, rosbags, Foxglove)
refuse. This writer instead ends the file after every chunk with a fresh ``DataEnd``,
summary section (schemas, channels, statistics, chunk and metadata indexes, summary
offsets), footer and closing magic, and writes the next chunk *over* that tail, together
with the new tail, in one ``pwrite`` call. At any moment the file on disk is therefore a
valid, indexed MCAP holding every chunk written so far; a kill loses at most the chunk in
progress (about ``flush_interval`` seconds of wall-clock time, see
:class:`~taskprio.logging.RunLogger`).

Records are built with the public record classes of the ``mcap`` package; Message records,
the hot path, are packed directly (opcode, length, channel, sequence, times, data).
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

__all__ = ["MAGIC", "McapFileWriter", "PackedLayout", "packed_layout"]

MAGIC = b"\x89MCAP0\r\n"
_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log, publish
_MESSAGE_FIXED = 2 + 4 + 8 + 8
_OP_MESSAGE = int(Opcode.MESSAGE)
_NO_TIME = 2**64 - 1  # chunk start before its first message


def _message_index(channel_id: int, records: list[tuple[int, int]]) -> bytes:
    """A MessageIndex record (opcode, length, channel, byte length of the (log time, offset)
    pairs, the pairs): what ``mcap.records.MessageIndex`` writes, in one struct call."""
    n = len(records)
    flat = [v for pair in records for v in pair]
    return struct.pack(f"<BQHI{2 * n}Q", Opcode.MESSAGE_INDEX, 2 + 4 + 16 * n, channel_id,
                       16 * n, *flat)


@dataclass(frozen=True)
class PackedLayout:
    """Message records of fixed sizes packed by one ``struct`` (see :func:`packed_layout`)."""

    channel_ids: tuple[int, ...]
    #: opcode, record length and channel of each record: bytes that never change.
    heads: tuple[bytes, ...]
    #: where each record starts in the packed bytes.
    offsets: tuple[int, ...]
    #: how many records before each one are on its channel (its sequence number's offset).
    nth: tuple[int, ...]
    packer: struct.Struct


_HEAD = struct.Struct("<BQH")  # opcode, record length, channel
_HEAD_REST = "IQQ"  # sequence, log time, publish time


def packed_layout(channel_ids: Sequence[int], payload_formats: Sequence[str]) -> PackedLayout:
    """The layout of Message records on ``channel_ids`` whose payloads have the fixed
    ``struct`` formats ``payload_formats`` (no byte-order character; little endian)."""
    heads, offsets, nth, fmt, offset = [], [], [], "<", 0
    seen: dict[int, int] = {}
    for channel_id, payload in zip(channel_ids, payload_formats, strict=True):
        size = struct.calcsize("<" + payload)
        heads.append(_HEAD.pack(_OP_MESSAGE, _MESSAGE_FIXED + size, channel_id))
        offsets.append(offset)
        nth.append(seen.get(channel_id, 0))
        seen[channel_id] = nth[-1] + 1
        fmt += f"{_HEAD.size}s{_HEAD_REST}{payload}"
        offset += _MESSAGE.size + size
    return PackedLayout(tuple(channel_ids), tuple(heads), tuple(offsets), tuple(nth),
                        struct.Struct(fmt))


def _record(record: object) -> bytes:
    builder = RecordBuilder()
    record.write(builder)  # type: ignore[attr-defined]
    return builder.end()


class McapFileWriter:
    """Writes an MCAP file that stays valid between chunks (see the module docstring).

    :param path: the file (created or truncated).
    :param profile: MCAP profile of the header (``"ros2"``).
    :param library: writer name in the header.
    :param compression: ``"zstd"``, ``"lz4"`` or ``""`` (none), per chunk.
    """

    def __init__(self, path: str | Path, profile: str, library: str,
                 compression: str = "zstd") -> None:
        if compression not in ("zstd", "lz4", ""):
            raise ValueError(f"compression must be 'zstd', 'lz4' or '', got {compression!r}")
        self.path = Path(path)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._compression = compression
        self._zstd = zstandard.ZstdCompressor(level=3) if compression == "zstd" else None
        self._chunk = bytearray()
        self._chunk_messages = 0
        self._chunk_start, self._chunk_end = _NO_TIME, 0
        self._index: dict[int, list[tuple[int, int]]] = {}
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._chunk_indexes = bytearray()
        self._metadata_indexes = bytearray()
        self._pending = bytearray()  # records outside chunks (metadata), not yet on disk
        self._pending_metadata: list[tuple[int, int, str]] = []  # offset in pending, len, name
        self.message_count = 0
        self._channel_counts: dict[int, int] = {}
        self._start_time: int | None = None
        self._end_time = 0
        self._chunk_count = self._metadata_count = 0
        self._closed = False
        head = MAGIC + _record(Header(profile=profile, library=library))
        self._data_end = 0
        self._file_size = 0
        self._write(head)  # a header and an empty summary: already a valid file

    # --------------------------------------------------------------------- registration
    def add_schema(self, schema_id: int, name: str, encoding: str, data: bytes) -> None:
        record = _record(Schema(id=schema_id, name=name, encoding=encoding, data=data))
        self._schemas.append(record)
        self._chunk += record

    def add_channel(self, channel_id: int, topic: str, message_encoding: str, schema_id: int,
                    metadata: Mapping[str, str]) -> None:
        record = _record(Channel(id=channel_id, topic=topic, message_encoding=message_encoding,
                                 schema_id=schema_id, metadata=dict(metadata)))
        self._channels.append(record)
        self._chunk += record

    # --------------------------------------------------------------------- data
    @property
    def chunk_bytes(self) -> int:
        """Uncompressed size of the chunk in progress, bytes."""
        return len(self._chunk)

    def add_message(self, channel_id: int, log_time: int, publish_time: int,
                    data: bytes) -> None:
        """Append one message to the chunk in progress (times in ns); its sequence number
        counts the channel's messages from 0."""
        chunk = self._chunk
        counts = self._channel_counts
        count = counts.get(channel_id, 0)
        counts[channel_id] = count + 1
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = []
        index.append((log_time, len(chunk)))
        chunk += _MESSAGE.pack(_OP_MESSAGE, _MESSAGE_FIXED + len(data), channel_id, count,
                               log_time, publish_time)
        chunk += data
        if log_time > self._chunk_end:
            self._chunk_end = log_time
        if log_time < self._chunk_start:
            self._chunk_start = log_time
        self._chunk_messages += 1
        self.message_count += 1

    def add_messages(self, log_time: int, messages: Sequence[tuple[int, bytes]]) -> None:
        """Append ``(channel_id, data)`` messages that share one log and publish time (ns),
        in order: the same records as one :meth:`add_message` call each, in one call."""
        if not messages:
            return
        chunk = self._chunk
        counts = self._channel_counts
        index_of = self._index
        pack, op, fixed = _MESSAGE.pack, _OP_MESSAGE, _MESSAGE_FIXED
        for channel_id, data in messages:
            count = counts.get(channel_id, 0)
            counts[channel_id] = count + 1
            index = index_of.get(channel_id)
            if index is None:
                index = index_of[channel_id] = []
            index.append((log_time, len(chunk)))
            chunk += pack(op, fixed + len(data), channel_id, count, log_time, log_time)
            chunk += data
        if log_time > self._chunk_end:
            self._chunk_end = log_time
        if log_time < self._chunk_start:
            self._chunk_start = log_time
        self._chunk_messages += len(messages)
        self.message_count += len(messages)

    def add_packed_messages(self, log_time: int, layout: PackedLayout,
                            payload_args: Sequence[Sequence[object]]) -> None:
        """Append one message per channel of ``layout`` (see :func:`packed_layout`), all
        at one log and publish time (ns), packed in one ``struct`` call; ``payload_args``
        holds, per message, the arguments of its payload format. The same records as
        :meth:`add_messages` of the payloads. Arguments that do not fit the formats raise
        ``struct.error`` and change nothing."""
        counts = self._channel_counts
        args: list[object] = []
        for channel_id, head, nth, payload in zip(layout.channel_ids, layout.heads,
                                                  layout.nth, payload_args, strict=True):
            args += (head, counts.get(channel_id, 0) + nth, log_time, log_time)
            args += payload
        data = layout.packer.pack(*args)  # before any bookkeeping: it may raise
        chunk = self._chunk
        index_of = self._index
        start = len(chunk)
        for channel_id, offset in zip(layout.channel_ids, layout.offsets, strict=True):
            counts[channel_id] = counts.get(channel_id, 0) + 1
            index = index_of.get(channel_id)
            if index is None:
                index = index_of[channel_id] = []
            index.append((log_time, start + offset))
        chunk += data
        if log_time > self._chunk_end:
            self._chunk_end = log_time
        if log_time < self._chunk_start:
            self._chunk_start = log_time
        n = len(layout.channel_ids)
        self._chunk_messages += n
        self.message_count += n

    def add_metadata(self, name: str, metadata: Mapping[str, str]) -> None:
        """A metadata record (written, with its index, at the next :meth:`flush`)."""
        self._finish_chunk_into_pending()
        record = _record(Metadata(name=name, metadata=dict(metadata)))
        self._pending_metadata.append((len(self._pending), len(record), name))
        self._pending += record
        self._metadata_count += 1

    def flush(self) -> None:
        """Write the chunk in progress and a new summary and footer: the file is complete."""
        self._finish_chunk_into_pending()
        if not self._pending and self._file_size > self._data_end:
            return  # nothing new since the last flush
        data_start = self._data_end
        body = bytes(self._pending)
        for offset, length, name in self._pending_metadata:
            self._metadata_indexes += _record(
                MetadataIndex(offset=data_start + offset, length=length, name=name))
        self._pending = bytearray()
        self._pending_metadata = []
        self._data_end = data_start + len(body)
        self._write(body, data_start)

    def close(self) -> None:
        """Flush and close the file. Idempotent."""
        if self._closed:
            return
        try:
            self.flush()
        finally:
            self._closed = True
            os.close(self._fd)

    # --------------------------------------------------------------------- internals
    def _finish_chunk_into_pending(self) -> None:
        """Compress the chunk in progress and append it and its message indexes to the
        pending bytes (chunk offsets are final: pending bytes go at ``_data_end``)."""
        if self._chunk_messages == 0:
            return
        raw = bytes(self._chunk)
        if self._compression == "zstd":
            payload = self._zstd.compress(raw)  # type: ignore[union-attr]
        elif self._compression == "lz4":
            import lz4.frame

            payload = lz4.frame.compress(raw)
        else:
            payload = raw
        chunk_offset = self._data_end + len(self._pending)
        chunk_record = _record(Chunk(
            message_start_time=self._chunk_start, message_end_time=self._chunk_end,
            uncompressed_size=len(raw), uncompressed_crc=zlib.crc32(raw),
            compression=self._compression, data=payload))
        index_start = chunk_offset + len(chunk_record)
        indexes = bytearray()
        offsets: dict[int, int] = {}
        for channel_id, records in self._index.items():
            offsets[channel_id] = index_start + len(indexes)
            indexes += _message_index(channel_id, records)
        if self._start_time is None or self._chunk_start < self._start_time:
            self._start_time = self._chunk_start
        self._end_time = max(self._end_time, self._chunk_end)
        self._chunk_indexes += _record(ChunkIndex(
            message_start_time=self._chunk_start, message_end_time=self._chunk_end,
            chunk_start_offset=chunk_offset, chunk_length=len(chunk_record),
            message_index_offsets=offsets, message_index_length=len(indexes),
            compression=self._compression, compressed_size=len(payload),
            uncompressed_size=len(raw)))
        self._pending += chunk_record
        self._pending += indexes
        self._chunk = bytearray()
        self._chunk_messages = 0
        self._index = {}
        self._chunk_start, self._chunk_end = _NO_TIME, 0
        self._chunk_count += 1

    def _tail(self, data_end: int) -> bytes:
        """DataEnd, summary section, footer and magic for a data section ending at
        ``data_end``."""
        out = bytearray(_record(DataEnd(data_section_crc=0)))
        summary_start = data_end + len(out)
        offsets: list[SummaryOffset] = []
        stats = _record(Statistics(
            message_count=self.message_count, schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=0,
            metadata_count=self._metadata_count, chunk_count=self._chunk_count,
            message_start_time=self._start_time or 0, message_end_time=self._end_time,
            channel_message_counts=dict(self._channel_counts)))
        groups = ((Opcode.SCHEMA, b"".join(self._schemas)),
                  (Opcode.CHANNEL, b"".join(self._channels)),
                  (Opcode.STATISTICS, stats),
                  (Opcode.CHUNK_INDEX, bytes(self._chunk_indexes)),
                  (Opcode.METADATA_INDEX, bytes(self._metadata_indexes)))
        summary = bytearray()
        for opcode, group in groups:
            if group:
                offsets.append(SummaryOffset(group_opcode=opcode,
                                             group_start=summary_start + len(summary),
                                             group_length=len(group)))
                summary += group
        offset_start = summary_start + len(summary)
        for offset in offsets:
            summary += _record(offset)
        footer_head = struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start,
                                  offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        out += summary
        out += _record(Footer(summary_start=summary_start, summary_offset_start=offset_start,
                              summary_crc=crc))
        out += MAGIC
        return bytes(out)

    def _write(self, body: bytes, at: int | None = None) -> None:
        """Write ``body`` at ``at`` (default: the start) followed by a fresh tail, in one
        call, over the previous tail."""
        at = 0 if at is None else at
        if at == 0:
            self._data_end = len(body)
        data = body + self._tail(at + len(body))
        view = memoryview(data)
        pos = at
        while view:
            n = os.pwrite(self._fd, view, pos)
            view, pos = view[n:], pos + n
        if pos < self._file_size:
            os.ftruncate(self._fd, pos)
        self._file_size = pos
