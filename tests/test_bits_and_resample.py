"""Bit packing against cantools, and the resampling rule."""

import cantools
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mad_data.can.bits import pack, to_raw
from mad_data.can.resample import hold, make_grid


@st.composite
def layouts(draw):
    big_endian = draw(st.booleans())
    length = draw(st.integers(1, 64))
    if big_endian:
        # Motorola: MSB at start bit; the field must fit in 8 bytes counting the DBC way
        first = draw(st.integers(0, 64 - length))  # position of the MSB in send order
        start = (first // 8) * 8 + (7 - first % 8)
    else:
        start = draw(st.integers(0, 64 - length))
    signed = draw(st.booleans()) if length > 1 else False
    return start, length, big_endian, signed


@settings(max_examples=300, deadline=None)
@given(layouts(), st.data())
def test_pack_matches_cantools_encode(layout, data):
    start, length, big_endian, signed = layout
    signal = cantools.database.can.Signal(
        name="S",
        start=start,
        length=length,
        byte_order="big_endian" if big_endian else "little_endian",
        is_signed=signed,
    )
    message = cantools.database.can.Message(frame_id=1, name="M", length=8, signals=[signal], strict=True)
    low, high = (-(1 << (length - 1)), (1 << (length - 1)) - 1) if signed else (0, (1 << length) - 1)
    value = data.draw(st.integers(low, high))
    raw = np.array([value & ((1 << length) - 1)], dtype=np.uint64)
    expected = message.encode({"S": value}, strict=False)
    assert bytes(pack([(raw, start, length, big_endian)], 1)[0]) == expected
    if length <= 52:  # physical → raw goes through float64
        assert to_raw(np.array([float(value)]), 1, 0, length, signed).tolist() == raw.tolist()


def test_grid_covers_the_log():
    assert make_grid(0.95, 10.0).tolist() == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]
    assert make_grid(1.0, 10.0)[-1] == 1.0


def test_hold_takes_last_value_and_refuses_long_gaps():
    times = np.array([0.05, 0.15, 0.25, 2.0, 2.1])
    values = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    grid = make_grid(2.6, 10.0)
    out, gaps = hold(times, values, grid, max_gap_s=1.0)
    assert np.isnan(out[0])  # before the first frame
    assert out[1] == 1.0 and out[2] == 2.0 and out[3] == 3.0
    assert out[12] == 3.0  # 0.95 s old: held
    assert np.isnan(out[13]) and np.isnan(out[19])  # more than 1 s old: not carried across the gap
    assert out[20] == 4.0 and out[21] == 5.0
    assert out[26] == 5.0  # 0.5 s after the last frame: still held
    assert gaps == 1
    out, _ = hold(times, values, make_grid(3.2, 10.0), max_gap_s=1.0)
    assert np.isnan(out[32]) and out[31] == 5.0  # more than max_gap_s after the last frame
