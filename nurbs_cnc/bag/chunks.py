"""Messages of an indexed MCAP file in log-time order, chunk by chunk, at an even pace.

Each chunk's message indexes (one record per channel: ``(log_time, offset)`` pairs) say where
its messages are and when they were received, so a chunk costs one decompression and one
numpy sort, and its messages are parsed one at a time as they are handed out. That keeps a
player's per-message cost flat: parsing a whole chunk into objects at once would stall the
schedule for milliseconds at every chunk boundary.

Chunks may overlap in time (messages arrive out of order across topics); chunks are loaded
in order of their first log time, and a message is handed out only once no chunk still to be
loaded can hold an earlier one. Equal times keep file order.
"""
from __future__ import annotations

import struct
from typing import BinaryIO, Iterator, Sequence

import numpy as np
from mcap.opcode import Opcode

_RECORD_HEAD = struct.Struct("<BQ")
# Message record: opcode, length, channel id, sequence, log time, publish time, then the data.
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
# Message index record: opcode, length, channel id, byte length of the (log time, offset) pairs.
_INDEX_HEAD = struct.Struct("<BQHI")
_PAIRS = np.dtype([("log_time", "<u8"), ("offset", "<u8")])


def chunk_records(stream: BinaryIO, index) -> bytes:
    """The uncompressed records of the chunk that ``index`` (an MCAP ChunkIndex) points to."""
    stream.seek(index.chunk_start_offset + _RECORD_HEAD.size)
    body = stream.read(index.chunk_length - _RECORD_HEAD.size)
    # message start/end time, uncompressed size, uncompressed crc, compression, records
    position = 8 + 8 + 8 + 4
    (name_length,) = struct.unpack_from("<I", body, position)
    position += 4
    compression = body[position:position + name_length].decode()
    position += name_length
    (records_length,) = struct.unpack_from("<Q", body, position)
    position += 8
    data = body[position:position + records_length]
    if compression == "zstd":                # the codecs are imported when a chunk needs one (lz4 is optional)
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=index.uncompressed_size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    if compression:
        raise ValueError(f"chunk at byte {index.chunk_start_offset}: unknown compression {compression!r}")
    return data


def _message_order(stream: BinaryIO, index, records: bytes, channel_ids) -> np.ndarray:
    """(log_time, offset) of the chunk's messages on ``channel_ids`` (None: all)."""
    pairs = []
    if index.message_index_offsets:
        for channel_id, offset in index.message_index_offsets.items():
            if channel_ids is not None and channel_id not in channel_ids:
                continue
            stream.seek(offset)
            head = stream.read(_INDEX_HEAD.size)
            _, _, _, length = _INDEX_HEAD.unpack(head)
            pairs.append(np.frombuffer(stream.read(length), dtype=_PAIRS))
    else:  # a writer that wrote no message indexes: walk the records
        found, offset = [], 0
        while offset < len(records):
            opcode, length = _RECORD_HEAD.unpack_from(records, offset)
            if opcode == Opcode.MESSAGE:
                _, _, channel_id, _, log_time, _ = _MESSAGE_HEAD.unpack_from(records, offset)
                if channel_ids is None or channel_id in channel_ids:
                    found.append((log_time, offset))
            offset += _RECORD_HEAD.size + length
        pairs.append(np.array(found, dtype=_PAIRS))
    return np.concatenate(pairs) if pairs else np.zeros(0, dtype=_PAIRS)


def ordered_messages(stream: BinaryIO, chunk_indexes: Sequence, channel_ids=None,
                     start_ns: int | None = None, end_ns: int | None = None
                     ) -> Iterator[tuple[int, int, int, int, bytes]]:
    """Yield ``(channel_id, sequence, log_time, publish_time, data)`` in log-time order.

    ``channel_ids`` (a set, None: all) and ``start_ns <= log time < end_ns`` select messages.
    """
    chunks = sorted(
        (c for c in chunk_indexes
         if (start_ns is None or c.message_end_time >= start_ns)
         and (end_ns is None or c.message_start_time < end_ns)
         and (channel_ids is None or not c.message_index_offsets
              or not channel_ids.isdisjoint(c.message_index_offsets))),
        key=lambda c: (c.message_start_time, c.chunk_start_offset))
    buffers: dict[int, bytes] = {}  # chunk file offset -> records, while messages of it wait
    pending = np.zeros(0, dtype=[("log_time", "<u8"), ("chunk", "<u8"), ("offset", "<u8")])
    for position, index in enumerate(chunks):
        records = chunk_records(stream, index)
        order = _message_order(stream, index, records, channel_ids)
        if start_ns is not None:
            order = order[order["log_time"] >= start_ns]
        if end_ns is not None:
            order = order[order["log_time"] < end_ns]
        if len(order):
            buffers[index.chunk_start_offset] = records
            fresh = np.empty(len(order), dtype=pending.dtype)
            fresh["log_time"], fresh["offset"] = order["log_time"], order["offset"]
            fresh["chunk"] = index.chunk_start_offset
            pending = np.concatenate([pending, fresh])
        if position + 1 < len(chunks):
            ready_mask = pending["log_time"] < chunks[position + 1].message_start_time
        else:
            ready_mask = np.ones(len(pending), dtype=bool)
        ready, pending = pending[ready_mask], pending[~ready_mask]
        ready = ready[np.lexsort((ready["offset"], ready["chunk"], ready["log_time"]))]
        for chunk, offset in zip(ready["chunk"].tolist(), ready["offset"].tolist()):
            records = buffers[chunk]
            _, length, channel_id, sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(records, offset)
            yield channel_id, sequence, log_time, publish_time, records[offset + _MESSAGE_HEAD.size:
                                                                         offset + _RECORD_HEAD.size + length]
        still = set(pending["chunk"].tolist())
        for chunk in [c for c in buffers if c not in still]:
            del buffers[chunk]
