"""Crash salvage: a killed run's log, rewritten as a valid, indexed MCAP file."""

from __future__ import annotations

from pathlib import Path

from mcap.records import Attachment, Channel, DataEnd, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from socs_mj.io.log.reader import read_records


def salvage(src: str | Path, dst: str | Path) -> int:
    """Rewrite what can be read of `src` (e.g. a killed run's log) as a valid, indexed `dst`.

    Returns the number of messages kept.
    """
    records = read_records(src).records
    header = records[0]
    kept = 0
    with open(dst, "wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start(profile=header.profile, library=header.library)
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for record in records:
            if isinstance(record, Schema) and record.id not in schemas:
                schemas[record.id] = writer.register_schema(
                    record.name, record.encoding, record.data
                )
            elif isinstance(record, Channel) and record.id not in channels:
                channels[record.id] = writer.register_channel(
                    record.topic,
                    record.message_encoding,
                    schemas.get(record.schema_id, 0),
                    record.metadata,
                )
            elif isinstance(record, Message) and record.channel_id in channels:
                writer.add_message(
                    channels[record.channel_id],
                    record.log_time,
                    record.data,
                    record.publish_time,
                    record.sequence,
                )
                kept += 1
            elif isinstance(record, Attachment):
                writer.add_attachment(
                    record.create_time,
                    record.log_time,
                    record.name,
                    record.media_type,
                    record.data,
                )
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, record.metadata)
            elif isinstance(record, DataEnd):
                break
        writer.finish()
    return kept
