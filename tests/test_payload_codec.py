"""The payload declaration mechanism (bridge.schemas.codec), tested once for every payload."""

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bridge.schemas.codec import (
    BIT, F32, F64, I8, U16, U64, Array, Enum, Flags, IPv4, Length, Nested, Records, Rest, SchemaError,
    Text, TextList, payload, wire,
)


class Colour(IntEnum):
    RED = 1
    BLUE = 2


@dataclass(frozen=True)
class Peer:
    host: str = wire(IPv4)
    port: int = wire(U16)


def _at_most_100(sample) -> None:
    if sample.count > 100:
        raise ValueError("count above 100")


@payload(7, tag=9, what="SAMPLE", order=(
    "t_us", "n_bands", "flags", "colour", "count", "gain", "name", "members", "bands", "grid", "peer",
    "trail", "peers", "extra", "body"), validate=_at_most_100)
@dataclass(frozen=True, eq=False)
class Sample:
    t_us: int = wire(U64)
    name: str = wire(Text())
    members: tuple[str, ...] = wire(TextList("member"))
    grid: np.ndarray = wire(Array("<f4", ("members", "n_bands")))
    bands: np.ndarray = wire(Array("<u2", ("n_bands",)))
    on: bool = wire(BIT)
    colour: Colour = wire(Enum(Colour, "colour"))
    count: int = wire(I8)
    gain: float = wire(F32)
    peer: Peer = wire(Nested(Peer))
    trail: np.ndarray | None = wire(Array("<f8", (3,), present="has_trail"))
    peers: tuple[Peer, ...] = wire(Records(Peer))
    extra: tuple[float, ...] = wire(Array("<f8", ("members",), as_type=tuple))
    body: bytes = wire(Rest())
    n_bands = Length(U16, of="bands")
    flags = Flags(on=1, has_trail=2)

    @property
    def has_trail(self) -> bool:
        return self.trail is not None

    def __eq__(self, other: object) -> bool:
        return self.encode() == other.encode()


def _sample(name="quad1", members=("a", "b"), trail=(1.0, 2.0, 3.0), count=-3) -> Sample:
    m = len(members)
    return Sample(2**40, name, members, np.arange(m * 3, dtype=np.float32).reshape(m, 3),
                  np.array([1, 2, 65535], np.uint16), True, Colour.BLUE, count, 0.5, Peer("10.0.0.1", 14550),
                  None if trail is None else np.array(trail), (Peer("127.0.0.1", 1),), tuple(range(m)),
                  b"\x00tail")


names = st.text(max_size=20).filter(lambda t: len(t.encode()) <= 255)


@given(names, st.lists(names, max_size=5), st.booleans(), st.integers(-128, 100))
def test_round_trip_gives_the_value_back(name, members, with_trail, count):
    sample = _sample(name, tuple(members), (1.0, 2.0, 3.0) if with_trail else None, count)
    back = Sample.decode(sample.encode())
    assert (back.name, back.members, back.on, back.colour, back.count) == (name, tuple(members), True,
                                                                           Colour.BLUE, count)
    np.testing.assert_array_equal(back.grid, sample.grid)
    assert back.grid.dtype == np.float32 and back.bands.dtype == np.uint16
    assert back.has_trail is with_trail and back.peer == Peer("10.0.0.1", 14550)
    assert back.extra == tuple(float(i) for i in range(len(members))) and back.body == b"\x00tail"
    assert back.n_bands == 3 and back == sample


def test_header_is_version_then_tag():
    assert _sample().encode()[:2] == bytes((7, 9))


def test_every_truncation_is_a_schema_error():
    data = _sample(trail=None).encode()
    body_start = len(data) - len(b"\x00tail")  # the trailing bytes may be cut anywhere
    for n in range(body_start):
        with pytest.raises(SchemaError, match="SAMPLE"):
            Sample.decode(data[:n])


def test_stray_bytes_after_a_fixed_message_are_a_schema_error():
    @payload(1, what="FIXED")
    @dataclass(frozen=True)
    class Fixed:
        t_us: int = wire(U64)
        value: float = wire(F64)

    data = Fixed(1, 2.0).encode()
    assert len(data) == Fixed.wire_layout.size == 17
    with pytest.raises(SchemaError, match="FIXED message of 18 bytes, expected 17"):
        Fixed.decode(data + b"\x00")


def test_stray_bytes_after_a_variable_message_are_a_schema_error():
    @payload(1, what="NAMED")
    @dataclass(frozen=True)
    class Named:
        name: str = wire(Text())

    with pytest.raises(SchemaError, match="1 stray bytes after NAMED message"):
        Named.decode(Named("a").encode() + b"\x00")


def test_wrong_version_and_wrong_tag_are_schema_errors():
    data = _sample().encode()
    with pytest.raises(SchemaError, match="SAMPLE message has schema version 8, expected 7"):
        Sample.decode(b"\x08" + data[1:])
    with pytest.raises(SchemaError, match="expected a SAMPLE message, got tag 3"):
        Sample.decode(data[:1] + b"\x03" + data[2:])


def test_name_too_long_is_refused_on_encoding():
    with pytest.raises(SchemaError, match="longer than 255 bytes"):
        _sample(name="x" * 256).encode()
    with pytest.raises(SchemaError, match="member"):
        _sample(members=("\u00e9" * 128,)).encode()  # 256 bytes of UTF-8


def test_bad_values_are_schema_errors_naming_them():
    data = _sample().encode()
    colour_at = 2 + 8 + 2 + 1
    with pytest.raises(SchemaError, match="unknown colour 5"):
        Sample.decode(data[:colour_at] + b"\x05" + data[colour_at + 1:])
    with pytest.raises(SchemaError, match="count above 100"):
        Sample.decode(data[:colour_at + 1] + b"\x7f" + data[colour_at + 2:])
    with pytest.raises(ValueError, match="count above 100"):
        _sample(count=101).encode()
    with pytest.raises(SchemaError, match="cannot encode SAMPLE message: cannot reshape"):
        Sample.encode(_replace(_sample(), grid=np.zeros((2, 2), np.float32)))
    with pytest.raises(SchemaError, match="IPv4"):
        Sample.encode(_replace(_sample(), peer=Peer("::1", 1)))
    with pytest.raises(SchemaError, match="cannot encode"):
        Sample.encode(_replace(_sample(), gain=1e300))


def test_non_utf8_name_is_a_schema_error():
    data = _sample(name="ab").encode()
    name_at = 2 + 8 + 2 + 1 + 1 + 1 + 4 + 1
    with pytest.raises(SchemaError, match="not UTF-8"):
        Sample.decode(data[:name_at] + b"\xff" + data[name_at + 1:])


def test_declaration_mistakes_are_caught_at_import():
    with pytest.raises(TypeError, match="no wire type"):
        payload(1)(dataclass(frozen=True)(type("A", (), {"__annotations__": {"x": int}})))
    with pytest.raises(TypeError, match="does not name each"):
        @payload(1, order=("x",))
        @dataclass(frozen=True)
        class B:
            x: int = wire(U64)
            y: int = wire(U64)
    with pytest.raises(TypeError, match="bits of no Flags item"):
        @payload(1)
        @dataclass(frozen=True)
        class C:
            on: bool = wire(BIT)


def _replace(sample: Sample, **changes) -> Sample:
    from dataclasses import replace
    return replace(sample, **changes)
