"""An MCAP writer whose messages cost one struct.pack each: the file mcap's Writer writes.

:class:`ChunkWriter` writes, byte for byte, the file that ``mcap.writer.Writer`` writes with its
defaults (zstd chunks of 1 MiB, every index, the summary with repeated schemas and channels,
statistics and summary offsets, the summary CRC and each chunk's CRC) for the same calls:
``start``, ``register_schema``, ``register_channel``, ``add_message``, ``add_metadata``,
``add_attachment``, ``finish``. Every record except the messages and their indexes is written
by mcap's own record classes (``mcap.records``).

Why the message path is written here: mcap's ``Writer.add_message`` spends about 7 us of Python
on every message (a ``Message`` dataclass, a record builder that writes a placeholder length,
seeks back and writes it again, one ``struct.pack`` per field, the statistics and the chunk
index), which is more than encoding a ROS 2 message as CDR, and most of a log's writing time.
Here a message is one ``struct.pack`` of its record header, its bytes appended to the chunk's
list, and two integers appended to its channel's index. tests/test_mcapwrite.py checks that
the files are identical to mcap's for random sequences of calls and small chunks.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping
from typing import IO

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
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
from mcap.writer import MCAP0_MAGIC

__all__ = ["CHUNK_SIZE", "ChunkWriter"]

CHUNK_SIZE = 1024 * 1024  # mcap's default: a chunk closes once its records pass this size
# Message record: opcode, record length, channel id, sequence, log time, publish time.
_MESSAGE = struct.Struct("<BQHIQQ")
_MESSAGE_FIELDS = 22
# Message index record: opcode, record length, channel id, byte length of the entries.
_INDEX_HEAD = struct.Struct("<BQHI")


class ChunkWriter:
    """Write an MCAP file to a binary stream, as ``mcap.writer.Writer`` does by default.

    Parameters
    ----------
    stream : binary file
        Open for writing, with ``tell``; not closed here.
    chunk_size : int
        A chunk is finished once its records pass this many bytes.
    """

    def __init__(self, stream: IO[bytes], chunk_size: int = CHUNK_SIZE) -> None:
        self._stream = stream
        self._chunk_size = chunk_size
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}  # messages per channel, in order of first message
        self._start = 0
        self._end = 0
        self._attachments = 0
        self._metadata = 0
        self._chunks = 0
        self._new_chunk()

    def _new_chunk(self) -> None:
        self._parts: list[bytes] = []
        self._size = 0
        self._indexes: dict[int, list[int]] = {}  # channel -> log time, offset, log time, ...

    def _record(self, record: Attachment | Channel | Header | Metadata | Schema) -> bytes:
        builder = RecordBuilder()
        record.write(builder)
        return bytes(builder.end())

    def start(self, profile: str = "", library: str = "") -> None:
        """Write the magic and the header record."""
        self._stream.write(MCAP0_MAGIC)
        self._stream.write(self._record(Header(profile, library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a schema (into the current chunk); return its id, from 1."""
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas[schema.id] = schema
        self._into_chunk(self._record(schema))
        return schema.id

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: Mapping[str, str]
    ) -> int:
        """Add a channel (into the current chunk); return its id, from 1."""
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=dict(metadata),
        )
        self._channels[channel.id] = channel
        self._into_chunk(self._record(channel))
        return channel.id

    def _into_chunk(self, record: bytes) -> None:
        self._parts.append(record)
        self._size += len(record)
        if self._size > self._chunk_size:
            self._finish_chunk()

    def add_message(
        self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0
    ) -> None:
        """Add a message to the current chunk, and finish the chunk if it is full.

        The chunk's and the file's message counts and times are taken from the indexes when
        the chunk is finished, not kept per message.
        """
        index = self._indexes.get(channel_id)
        if index is None:
            index = self._indexes[channel_id] = []
        index += (log_time, self._size)
        self._parts += (
            _MESSAGE.pack(
                Opcode.MESSAGE,
                _MESSAGE_FIELDS + len(data),
                channel_id,
                sequence,
                log_time,
                publish_time,
            ),
            data,
        )
        self._size += _MESSAGE.size + len(data)
        if self._size > self._chunk_size:
            self._finish_chunk()

    def _finish_chunk(self) -> None:
        if not self._indexes:  # schemas and channels alone wait for a message
            return
        self._chunks += 1
        start = min(min(entries[::2]) for entries in self._indexes.values())
        end = max(max(entries[::2]) for entries in self._indexes.values())
        for channel_id, entries in self._indexes.items():
            self._counts[channel_id] = self._counts.get(channel_id, 0) + len(entries) // 2
        self._start = start if self._chunks == 1 else min(self._start, start)
        self._end = max(self._end, end)
        raw = b"".join(self._parts)
        compressed = zstandard.compress(raw)
        chunk = Chunk(
            compression="zstd",
            data=compressed,
            message_start_time=start,
            message_end_time=end,
            uncompressed_crc=zlib.crc32(raw),
            uncompressed_size=len(raw),
        )
        builder = RecordBuilder()
        chunk.write(builder)
        record = builder.end()
        offset = self._stream.tell()
        self._stream.write(record)
        index = ChunkIndex(
            message_start_time=start,
            message_end_time=end,
            chunk_start_offset=offset,
            chunk_length=len(record),
            message_index_offsets={},
            message_index_length=0,
            compression="zstd",
            compressed_size=len(compressed),
            uncompressed_size=len(raw),
        )
        at = self._stream.tell()
        length = 0
        for channel_id, entries in self._indexes.items():
            index.message_index_offsets[channel_id] = at + length
            body = struct.pack(f"<{len(entries)}Q", *entries)
            head = _INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + len(body), channel_id, len(body))
            self._stream.write(head)
            self._stream.write(body)
            length += len(head) + len(body)
        index.message_index_length = length
        self._chunk_indexes.append(index)
        self._new_chunk()

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write a metadata record (outside the chunks) and index it."""
        record = self._record(Metadata(name=name, metadata=dict(data)))
        offset = self._stream.tell()
        self._stream.write(record)
        self._metadata += 1
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=len(record), name=name))

    def add_attachment(
        self, create_time: int, log_time: int, name: str, media_type: str, data: bytes
    ) -> None:
        """Write an attachment record (outside the chunks) and index it."""
        record = self._record(
            Attachment(
                create_time=create_time,
                log_time=log_time,
                name=name,
                media_type=media_type,
                data=data,
            )
        )
        offset = self._stream.tell()
        self._stream.write(record)
        self._attachments += 1
        self._attachment_indexes.append(
            AttachmentIndex(
                offset=offset,
                length=len(record),
                create_time=create_time,
                log_time=log_time,
                data_size=len(data),
                name=name,
                media_type=media_type,
            )
        )

    def finish(self) -> None:
        """Finish the last chunk; write the data end, the summary, the footer and the magic."""
        self._finish_chunk()
        builder = RecordBuilder()
        DataEnd(0).write(builder)
        self._stream.write(builder.end())
        summary_start = self._stream.tell()
        summary = RecordBuilder()
        offsets: list[SummaryOffset] = []
        statistics = Statistics(
            attachment_count=self._attachments,
            channel_count=len(self._channels),
            channel_message_counts=self._counts,
            chunk_count=self._chunks,
            message_count=sum(self._counts.values()),
            metadata_count=self._metadata,
            message_start_time=self._start,
            message_end_time=self._end,
            schema_count=len(self._schemas),
        )
        groups = (
            (Opcode.SCHEMA, list(self._schemas.values())),
            (Opcode.CHANNEL, list(self._channels.values())),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, self._attachment_indexes),
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        )
        for opcode, records in groups:
            group_start = summary.count
            for record in records:
                record.write(summary)
            offsets.append(
                SummaryOffset(
                    group_opcode=opcode,
                    group_start=summary_start + group_start,
                    group_length=summary.count - group_start,
                )
            )
        offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        crc = zlib.crc32(
            struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start),
            zlib.crc32(data),
        )
        self._stream.write(data)
        builder = RecordBuilder()
        Footer(
            summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc
        ).write(builder)
        self._stream.write(builder.end())
        self._stream.write(MCAP0_MAGIC)
