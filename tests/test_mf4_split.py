"""Issue 25, point 1: the numpy splitter of unsorted MDF 4 blocks finds the records a plain
record-by-record scan finds, whatever the record sizes (mixed, all equal, sizes sharing a
factor), record id widths, VLSD records among them (short and long), and cut records at the end;
a record id no channel group has is Corrupt at its byte."""

from __future__ import annotations

import numpy as np
import pytest

from mad_data.can.readers import mf4_split
from mad_data.can.readers.mf4_layout import Corrupt


def stream(seed: int, id_size: int, sizes: dict[int, int], count: int, long_vlsd: int = 0, cut: int = 0):
    """(bytes, {record id: [record bytes]}) of ``count`` random records; VLSD records (size 0)
    of 0-40 bytes, or up to ``long_vlsd``."""
    rng = np.random.default_rng(seed)
    ids = list(sizes)
    parts, expected = [], {rid: [] for rid in ids}
    for _ in range(count):
        rid = ids[rng.integers(len(ids))]
        size = sizes[rid]
        if size:
            body = rng.integers(0, 256, size, dtype=np.uint8).tobytes()
            expected[rid].append(body)
        else:
            length = int(rng.integers(0, max(41, long_vlsd)))
            body = length.to_bytes(4, "little") + rng.integers(0, 256, length, dtype=np.uint8).tobytes()
        parts.append(rid.to_bytes(id_size, "little") + body)
    data = b"".join(parts)
    if cut:
        last = parts[-1]
        data = data[: len(data) - len(last) + min(cut, len(last) - 1)]
        rid = int.from_bytes(last[:id_size], "little")
        if sizes[rid]:
            expected[rid].pop()
    return data, expected, len(data) - (min(cut, len(parts[-1]) - 1) if cut else 0)


CASES = {
    "mixed one-byte ids": (1, {1: 16, 2: 19, 3: 13, 4: 7, 9: 0}),
    "all one size": (1, {1: 16, 2: 16}),
    "sizes sharing a factor": (2, {300: 16, 301: 32, 302: 8}),
    "four-byte ids": (4, {7: 12, 70000: 20, 9: 0}),
    "eight-byte ids": (8, {1: 16, 2: 72}),
}


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("seed", [1, 2])
def test_the_splitter_finds_the_records_a_scan_finds(name, seed):
    id_size, sizes = CASES[name]
    data, expected, tail = stream(seed, id_size, sizes, 20_000, cut=5 * seed)
    wanted = {rid: size for rid, size in sizes.items() if size}
    found, carry = mf4_split.split(np.frombuffer(data, np.uint8), id_size, sizes, wanted, 4096)
    assert carry == tail
    for rid, size in wanted.items():
        rows = found.get(rid, np.zeros((0, size), np.uint8))
        assert rows.shape == (len(expected[rid]), size)
        assert rows.tobytes() == b"".join(expected[rid]), rid


def test_long_vlsd_records_on_the_chain_are_followed():
    sizes = {1: 16, 2: 19, 5: 0}
    data, expected, tail = stream(3, 1, sizes, 20_000, long_vlsd=5000)
    found, carry = mf4_split.split(np.frombuffer(data, np.uint8), 1, sizes, {1: 16, 2: 19}, 0)
    assert carry == tail == len(data)
    assert found[1].tobytes() == b"".join(expected[1]) and found[2].tobytes() == b"".join(expected[2])


def test_an_unknown_record_id_is_corrupt_at_its_byte():
    sizes = {1: 16, 2: 19}
    data, _, _ = stream(4, 1, sizes, 10_000)
    records = bytearray(data)
    at = 17 * 40  # a record start when the first 40 records are all of id 1
    records[: 17 * 41] = b"".join(b"\x01" + bytes(16) for _ in range(41))
    records[at] = 200
    with pytest.raises(Corrupt) as caught:
        mf4_split.split(np.frombuffer(bytes(records), np.uint8), 1, sizes, {1: 16, 2: 19}, 4096)
    assert caught.value.offset == 4096
    assert caught.value.what == f"record id 200 at byte {at} of the block's records: no channel group has it"
