"""Repair a damaged run log: rewrite what can be read as a complete, indexed MCAP.

A log written by :class:`~taskprio.logging.RunLogger` is complete after every chunk, so a
killed run normally needs no repair. A file can still be damaged: a crash in the middle of
a chunk write, a partial copy, a log of an older version that had no summary until it was
closed. :func:`repair_log` reads the records in file order (checking CRCs), stops at the
first incomplete or corrupt one, and writes everything before it (schemas, channels,
metadata, messages) into a new file that every MCAP reader opens; the original is kept
beside it as ``<name>.damaged``. In a run folder without ``summary.json`` (the process was
killed) it writes one that says so.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from .mcap_log import _resolve as _log_path
from .mcap_writer import MAGIC, McapFileWriter

__all__ = ["RepairResult", "log_is_complete", "repair_log"]

_CHUNK_BYTES = 1024 * 1024


@dataclass(frozen=True)
class RepairResult:
    """What :func:`repair_log` did.

    Attributes:
        path: the log.
        was_complete: the file already had a valid summary and footer (nothing rewritten).
        messages: messages in the (repaired) file.
        end_time_s: log time of the last message, s (0 without messages).
        error: what stopped the reading of the damaged file (``None`` if it was complete).
        backup: where the damaged original was kept (``None`` if nothing was rewritten).
        summary_written: a ``summary.json`` saying the run was killed was written.
    """

    path: Path
    was_complete: bool
    messages: int
    end_time_s: float
    error: str | None = None
    backup: Path | None = None
    summary_written: bool = False


def _resolve(path: str | Path) -> Path:
    """The log at ``path`` (a run folder or the file), checked to start as an MCAP file."""
    p = _log_path(path)
    with open(p, "rb") as fh:
        if fh.read(len(MAGIC)) != MAGIC:
            raise ValueError(f"{p} is not an MCAP file (it does not start with the MCAP magic)")
    return p


def log_is_complete(path: str | Path) -> tuple[bool, int, float]:
    """``(complete, messages, end_time_s)``: whether indexed readers open ``path`` (a valid
    footer and summary with statistics), and what its summary counts."""
    try:
        with open(path, "rb") as fh:
            summary = make_reader(fh).get_summary()
    except Exception:
        return False, 0, 0.0
    if summary is None or summary.statistics is None:
        return False, 0, 0.0
    stats = summary.statistics
    end = stats.message_end_time * 1e-9 if stats.message_count else 0.0
    return True, stats.message_count, end


def repair_log(path: str | Path, force: bool = False) -> RepairResult:
    """Rewrite a damaged log (a ``.mcap`` file or a run folder) as a complete MCAP.

    Args:
        path: the log, or a run folder holding ``run.mcap``.
        force: rewrite even a file whose summary and footer are valid.

    Raises:
        FileNotFoundError: no such log.
        ValueError: the file is not an MCAP file at all.
    """
    p = _resolve(path)
    complete, count, end = log_is_complete(p)
    result = RepairResult(p, True, count, end) if complete and not force else _rewrite(p)
    summary_written = _write_killed_summary(p.parent, result) if p.name == "run.mcap" else False
    if summary_written:
        result = RepairResult(result.path, result.was_complete, result.messages,
                              result.end_time_s, result.error, result.backup, True)
    return result


def _rewrite(p: Path) -> RepairResult:
    tmp = p.with_name(p.name + ".repairing")
    error: str | None = None
    header_profile, library = "ros2", "taskprio repair"
    writer = McapFileWriter(tmp, profile=header_profile, library=library)
    end_ns = 0
    try:
        with open(p, "rb") as fh:
            schemas: set[int] = set()
            channels: set[int] = set()
            try:
                for record in StreamReader(fh, validate_crcs=True).records:
                    if isinstance(record, Schema) and record.id not in schemas:
                        schemas.add(record.id)
                        writer.add_schema(record.id, record.name, record.encoding, record.data)
                    elif isinstance(record, Channel) and record.id not in channels:
                        channels.add(record.id)
                        writer.add_channel(record.id, record.topic, record.message_encoding,
                                           record.schema_id, record.metadata)
                    elif isinstance(record, Metadata):
                        writer.add_metadata(record.name, record.metadata)
                    elif isinstance(record, Message) and record.channel_id in channels:
                        writer.add_message(record.channel_id, record.log_time,
                                           record.publish_time, record.data)
                        end_ns = max(end_ns, record.log_time)
                        if writer.chunk_bytes >= _CHUNK_BYTES:
                            writer.flush()
            except Exception as exc:  # the damaged tail: keep what came before
                error = f"{type(exc).__name__}: {exc}".rstrip(": ")
        messages = writer.message_count
    finally:
        writer.close()
    backup = p.with_name(p.name + ".damaged")
    os.replace(p, backup)
    os.replace(tmp, p)
    return RepairResult(p, False, messages, end_ns * 1e-9, error or "no summary or footer",
                        backup)


def _write_killed_summary(run_dir: Path, result: RepairResult) -> bool:
    """A ``summary.json`` for a run that died before writing one; False if one exists."""
    path = run_dir / "summary.json"
    if path.exists():
        return False
    mission = ""
    try:
        with open(result.path, "rb") as fh:
            for record in make_reader(fh).iter_metadata():
                if record.name == "mission":
                    mission = record.metadata.get("name", "")
    except Exception:  # no metadata index: the summary says less
        pass
    summary = {
        "mission": mission,
        "success": False,
        "failure_reason": "the run was killed before it finished (no summary was written); "
                          "this summary was written by taskprio repair from the log",
        "killed": True,
        "sim_time_s": round(result.end_time_s, 3),
        "log_messages": result.messages,
        "log_repaired": not result.was_complete,
    }
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return True
