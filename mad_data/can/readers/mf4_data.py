"""The records of an MDF 4 data group, block by block, straight from its data blocks.

A data group's data link is a DT block (records), a DZ block (a DT deflated, possibly transposed
column by column), a DL list of such blocks (chained by its next link) or an HL block heading a
DL chain. The leaves are listed first (cheap: no data is read), their stated inflated sizes added
up against the inflate limit, then each is read once: at most one block's records (and the
record cut at its end) are in memory at a time.

A sorted data group holds one channel group's records back to back. An unsorted one prefixes
each record with its channel group's record id; records of different sizes interleave, so finding
them is a sequential scan: asammdf's compiled splitter (``cutils.sort_data_block``) does it when
present, a Python loop otherwise. Either way every byte of a block must be accounted for, or the
block is corrupt.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator

import numpy as np

from mad_data.can.readers.mf4_blocks import _DZ, inflate_block
from mad_data.can.readers.mf4_layout import Blocks, Corrupt, DataGroup, Field, Unsupported

_DL_DATA = struct.Struct("<B3xI")  # flags, reserved, count
_HL_DATA = struct.Struct("<HB")  # flags, zip type
_ID_FORMATS = {1: "<B", 2: "<H", 4: "<I", 8: "<Q"}
#: records handed on at once from one (large, uncompressed) DT block
PIECE_RECORDS = 262_144

try:  # asammdf's C splitter of unsorted records (asammdf is a dependency; its helpers may move)
    from asammdf.blocks.cutils import sort_data_block as _c_split
except ImportError:  # pragma: no cover
    _c_split = None


def leaves(blocks: Blocks, offset: int) -> list[tuple[int, bytes]]:
    """``(offset, id)`` of every DT or DZ block of a data group's data, in order."""
    if not offset:
        return []
    out: list[tuple[int, bytes]] = []
    ident, _, links, start = blocks.header(offset, (b"##DT", b"##DZ", b"##DL", b"##HL", b"##DV", b"##DI"))
    if ident in (b"##DV", b"##DI"):
        raise Unsupported("column-oriented data (DV/DI blocks)")
    if ident == b"##HL":
        _, zip_type = _HL_DATA.unpack_from(blocks.data, start)
        if zip_type not in (0, 1):
            raise Unsupported(f"compression {zip_type}")
        offset, ident = links[0], b"##DL"
        if not offset:
            return []
    if ident != b"##DL":
        return [(offset, _leaf(blocks, offset, ident))]
    seen = set()
    while offset:
        if offset in seen:
            raise Corrupt(offset, "the data list chain loops")
        seen.add(offset)
        _, _, links, start = blocks.header(offset, (b"##DL",))
        _, count = _DL_DATA.unpack_from(blocks.data, start)
        if count != len(links) - 1:
            raise Corrupt(offset, f"a data list of {count} blocks with {len(links) - 1} links to them")
        for link in links[1:]:
            if link:
                ident = blocks.header(link, (b"##DT", b"##DZ", b"##DV", b"##DI"))[0]
                out.append((link, _leaf(blocks, link, ident)))
        offset = links[0]
    return out


def _leaf(blocks: Blocks, offset: int, ident: bytes) -> bytes:
    if ident in (b"##DV", b"##DI"):
        raise Unsupported("column-oriented data (DV/DI blocks)")
    if ident == b"##DZ":
        original_type, zip_type = _DZ.unpack_from(blocks.data, offset)[4:6]
        if original_type != b"DT":
            raise Unsupported(f"a DZ block of {original_type!r} data")
        if zip_type not in (0, 1):
            raise Unsupported(f"compression {zip_type}")
    return ident


def stated_inflated(blocks: Blocks, found: list[tuple[int, bytes]]) -> Iterator[tuple[int, int]]:
    """``(offset, inflated bytes it states)`` of each DZ block."""
    for offset, ident in found:
        if ident == b"##DZ":
            yield offset, _DZ.unpack_from(blocks.data, offset)[8]


def block_bytes(blocks: Blocks, offset: int, ident: bytes, length_to: int | None = None):
    """The records a leaf block holds (a view of the map for a DT block). ``length_to``: where
    a DT block whose length was never written (an unfinished file's last) really ends."""
    if ident == b"##DT":
        length = struct.unpack_from("<Q", blocks.data, offset + 8)[0] if length_to is None else length_to - offset
        return memoryview(blocks.data)[offset + 24 : offset + length]
    try:
        return inflate_block(blocks.data, offset, blocks.size)
    except ValueError as exc:
        raise Corrupt(offset, f"compressed (DZ) block: {exc}") from None


def records(group: DataGroup, pieces: Iterator[tuple[int, object]]) -> Iterator[dict[int, np.ndarray]]:
    """Per piece of data: ``{record id: (n, size) uint8 records}`` of the CAN groups (the record
    ids stripped), records cut by a block's end completed by the next block."""
    wanted = {g.record_id: g.record_bytes for g in group.groups}
    carry = b""
    for offset, piece in pieces:
        if group.id_size == 0:
            size = group.groups[0].record_bytes
            if not size:
                raise Corrupt(offset, "records of 0 bytes")
            start = 0
            if carry:
                need = size - len(carry)
                head = carry + bytes(piece[:need])
                if len(head) < size:
                    carry = head
                    continue
                yield {group.groups[0].record_id: np.frombuffer(head, np.uint8).reshape(1, size)}
                start = need
            whole = (len(piece) - start) // size
            for first in range(0, whole, PIECE_RECORDS):
                n = min(PIECE_RECORDS, whole - first)
                at = start + first * size
                yield {group.groups[0].record_id: np.frombuffer(piece, np.uint8, n * size, at).reshape(n, size)}
            carry = bytes(piece[start + whole * size :])
            continue
        buffer = carry + bytes(piece) if carry else bytes(piece)
        split, carry = _split(buffer, group, offset)
        yield {
            rid: np.frombuffer(b"".join(parts), np.uint8).reshape(len(parts), wanted[rid])
            for rid, parts in split.items()
            if rid in wanted and parts
        }


def _split(buffer: bytes, group: DataGroup, offset: int) -> tuple[dict[int, list[bytes]], bytes]:
    """``({record id: [record bytes…]}, the cut record at the end)`` of an unsorted buffer."""
    sizes = group.sizes
    id_size = group.id_size
    parts: dict[int, list[bytes]] = {rid: [] for rid in sizes}
    if _c_split is not None:
        rest = _c_split(buffer, parts, sizes, id_size, struct.Struct(_ID_FORMATS[id_size]).unpack_from)
        used = sum(len(p) * (sizes[rid] + id_size) for rid, p in parts.items() if sizes[rid])
        used += sum(sum(map(len, p)) + len(p) * id_size for rid, p in parts.items() if not sizes[rid])
        if used + len(rest) != len(buffer):
            at = used  # the C splitter stops at a record id it does not know
            rid = int.from_bytes(buffer[at : at + id_size], "little")
            raise Corrupt(offset, f"record id {rid} at byte {at} of the block's records: no channel group has it")
        return parts, bytes(rest)
    at, end = 0, len(buffer)
    while at + id_size <= end:
        rid = int.from_bytes(buffer[at : at + id_size], "little")
        size = sizes.get(rid)
        if size is None:
            raise Corrupt(offset, f"record id {rid} at byte {at} of the block's records: no channel group has it")
        body = at + id_size
        if size == 0:
            if body + 4 > end:
                break
            size = 4 + int.from_bytes(buffer[body : body + 4], "little")
        if body + size > end:
            break
        parts[rid].append(buffer[body : body + size])
        at = body + size
    return parts, buffer[at:]


def values(field: Field, rows: np.ndarray, first: int) -> np.ndarray:
    """A field's converted values over ``rows`` (records), ``first`` the index of the first."""
    n = rows.shape[0]
    if field.kind == "virtual":
        raw = np.arange(first, first + n, dtype=np.uint64)
    elif field.kind == "bytes":
        return rows[:, field.byte_offset : field.byte_offset + field.bit_count // 8]
    else:
        width = (field.bit_offset + field.bit_count + 7) // 8
        window = np.zeros((n, 8), np.uint8)
        window[:, :width] = rows[:, field.byte_offset : field.byte_offset + width]
        raw = window.view("<u8")[:, 0]
        if field.data_type == 4:
            raw = raw.view("<f8") if field.bit_count == 64 else raw.astype("<u4").view("<f4")
        else:
            if field.bit_offset:
                raw >>= np.uint64(field.bit_offset)
            if field.bit_count < 64:
                raw &= np.uint64((1 << field.bit_count) - 1)
            if field.data_type == 2:
                raw = raw.view(np.int64)
                if field.bit_count < 64:
                    raw = (raw ^ (1 << (field.bit_count - 1))) - (1 << (field.bit_count - 1))
    kind, table = field.conversion.kind, field.conversion.values
    if kind == 1:
        return raw.astype(np.float64) * table[1] + table[0]
    if kind == 5:
        keys, mapped = np.asarray(table[0::2]), np.asarray(table[1::2])
        order = np.argsort(keys, kind="stable")
        keys, mapped = keys[order], mapped[order]
        x = raw.astype(np.float64)
        right = np.clip(np.searchsorted(keys, x), 0, keys.size - 1)
        left = np.clip(right - 1, 0, keys.size - 1)
        nearer = np.where(np.abs(x - keys[left]) <= np.abs(keys[right] - x), left, right)
        return mapped[nearer]
    return raw
