"""The vectorised decoder against cantools, over random signal layouts."""

import cantools
import numpy as np
from cantools.database.can import Message, Signal
from cantools.database.conversion import BaseConversion
from hypothesis import given, settings
from hypothesis import strategies as st

from mad_data.can.decode import decode, plan_signal


@st.composite
def signal_layout(draw, payload_bytes):
    bits = payload_bytes * 8
    big_endian = draw(st.booleans())
    is_float = draw(st.booleans()) and draw(st.booleans())
    length = draw(st.sampled_from([32, 64])) if is_float else draw(st.integers(1, 64))
    length = min(length, bits)
    if is_float and length not in (32, 64):
        is_float = False
    first = draw(st.integers(0, bits - length))  # first bit in send order (big) or LSB (little)
    start = (first // 8) * 8 + (7 - first % 8) if big_endian else first
    signed = (not is_float) and length > 1 and draw(st.booleans())
    scale = draw(st.sampled_from([1, 0.1, 0.01, 0.5, 0.125, 0.00390625, 2.5, -1.0]))
    offset = draw(st.sampled_from([0, -40, 100.5, 0.25, -1000]))
    return dict(
        start=start,
        length=length,
        byte_order="big_endian" if big_endian else "little_endian",
        is_signed=signed,
        is_float=is_float,
        scale=scale,
        offset=offset,
    )


def make_signal(name, layout, **extra):
    conversion = BaseConversion.factory(scale=layout["scale"], offset=layout["offset"], is_float=layout["is_float"])
    return Signal(
        name=name,
        start=layout["start"],
        length=layout["length"],
        byte_order=layout["byte_order"],
        is_signed=layout["is_signed"],
        conversion=conversion,
        **extra,
    )


def same(ours, theirs):
    """Telemetry is float64: our value must be cantools' value as a float64, exactly."""
    theirs = float(theirs)
    return (np.isnan(ours) and np.isnan(theirs)) or ours == theirs


@settings(max_examples=400, deadline=None)
@given(st.data(), st.sampled_from([8, 8, 8, 16, 64]))
def test_decode_matches_cantools(data, payload_bytes):
    layout = data.draw(signal_layout(payload_bytes))
    message = Message(frame_id=0x123, name="M", length=payload_bytes, signals=[make_signal("S", layout)], strict=False)
    rows = data.draw(st.lists(st.binary(min_size=payload_bytes, max_size=payload_bytes), min_size=1, max_size=20))
    matrix = np.frombuffer(b"".join(rows), np.uint8).reshape(len(rows), payload_bytes)
    values, carried = decode(matrix, plan_signal(message, "S"))
    assert carried.all()
    for row, payload in enumerate(rows):
        expected = message.decode(payload, decode_choices=False)["S"]
        assert same(values[row], expected), (layout, payload.hex(), values[row], expected)


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_multiplexed_signals_match_cantools(data):
    selector = Signal(name="MUX", start=0, length=3, byte_order="little_endian", is_multiplexer=True)
    layout_a = data.draw(
        signal_layout(8).filter(
            lambda layout: (
                layout["byte_order"] == "little_endian"
                and layout["start"] >= 8
                and layout["start"] + layout["length"] <= 64
                and not layout["is_float"]
            )
        )
    )
    layout_b = dict(layout_a, start=8, length=16, is_signed=False, is_float=False)
    ids_a = sorted(set(data.draw(st.lists(st.integers(0, 7), min_size=1, max_size=3))))
    signals = [
        selector,
        make_signal("A", layout_a, multiplexer_ids=ids_a, multiplexer_signal="MUX"),
        make_signal(
            "B", layout_b, multiplexer_ids=[v for v in range(8) if v not in ids_a] or [7], multiplexer_signal="MUX"
        ),
    ]
    message = Message(frame_id=0x3E1, name="MX", length=8, signals=signals, strict=False)
    rows = data.draw(st.lists(st.binary(min_size=8, max_size=8), min_size=1, max_size=30))
    matrix = np.frombuffer(b"".join(rows), np.uint8).reshape(len(rows), 8)
    for name in ("A", "B", "MUX"):
        values, carried = decode(matrix, plan_signal(message, name))
        for row, payload in enumerate(rows):
            expected = message.decode(payload, decode_choices=False)
            assert carried[row] == (name in expected)
            if name in expected:
                assert same(values[row], expected[name])


def test_sample_database_signals():
    """Every signal of the sample DBC on random payloads; frames cantools refuses (an undefined
    multiplexer value) are the ones :func:`undecodable` flags."""
    from conftest import RAW
    from mad_data.can.decode import undecodable

    db = cantools.database.load_file(str(RAW / "can" / "vehicle.dbc"))
    rng = np.random.default_rng(7)
    refused = 0
    for message in db.messages:
        matrix = rng.integers(0, 256, size=(200, 8), dtype=np.uint8)
        flagged = undecodable(matrix, np.full(200, 8), message)
        plans = {s.name: plan_signal(message, s.name) for s in message.signals}
        decoded = {name: decode(matrix, plan) for name, plan in plans.items()}
        for row in range(200):
            try:
                expected = message.decode(bytes(matrix[row]), decode_choices=False)
            except cantools.database.DecodeError:
                assert flagged[row]
                refused += 1
                continue
            assert not flagged[row]
            for name, (values, carried) in decoded.items():
                assert carried[row] == (name in expected)
                if name in expected:
                    assert values[row] == expected[name]
    assert refused > 0  # CLUSTER_INFO's PAGE 3 is not defined
    assert undecodable(np.zeros((2, 8), np.uint8), np.array([7, 8]), db.get_message_by_name("PEDALS")).tolist() == [
        True,
        False,
    ]
