"""Round trips and rejection of the lockstep wire format."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from bridge.schemas.clock import (
    Done,
    JoinReply,
    JoinRequest,
    SchemaError,
    SenderBlock,
    Tick,
    TickKind,
    decode_done,
    as_answer,
    decode_messages,
    decode_tick,
    done_is_answer,
    done_on_peers,
    encode_done,
    encode_grant,
    encode_messages,
    encode_report_request,
)
from bridge.schemas.keys import RunKeys, validate_relative_key

keys_st = st.lists(st.sampled_from(["a", "b1", "state", "net", "rx", "x-y"]), min_size=1, max_size=4).map("/".join)
messages_st = st.lists(
    st.tuples(st.integers(0, 2**32 - 1), keys_st, st.binary(max_size=64)), max_size=8
)


@given(messages_st)
def test_message_block_round_trip(messages):
    block = encode_messages(messages)
    decoded = decode_messages("sender", block, len(messages))
    assert [(m.seq, m.key, m.payload) for m in decoded] == messages
    assert all(m.sender == "sender" for m in decoded)


@given(
    st.integers(0, 2**63),
    st.integers(0, 2**63),
    st.sampled_from(list(TickKind)),
    st.lists(st.tuples(st.sampled_from(["a", "bb", "c_c"]), messages_st), max_size=3),
)
def test_tick_round_trip(step, t_us, kind, senders):
    blocks = tuple(SenderBlock(name, len(m), encode_messages(m)) for name, m in senders)
    tick = Tick(step, t_us, kind, blocks)
    again = Tick.decode(tick.encode())
    assert again == tick
    expected = [(name, seq, key, payload) for name, ms in senders for seq, key, payload in ms]
    assert [(m.sender, m.seq, m.key, m.payload) for m in again.messages()] == expected


@given(st.integers(0, 2**63), messages_st, st.booleans(), st.dictionaries(st.text(max_size=5), st.integers()))
def test_done_round_trip(step, messages, final, summary):
    done = Done(step, len(messages), encode_messages(messages), final, summary if final else {})
    assert Done.decode(done.encode()) == done


@given(st.integers(0, 2**63), messages_st, st.booleans(), st.booleans())
def test_done_on_peers_flag_round_trip(step, messages, final, on_peers):
    block = encode_messages(messages)
    data = encode_done(step, len(messages), block, final, {"x": 1} if final else None, on_peers=on_peers)
    assert done_on_peers(data) is on_peers
    assert decode_done(data) == (step, len(messages), block, final, {"x": 1} if final else {})


def test_grant_is_a_tick_naming_the_horizon():
    assert Tick.decode(encode_grant(40)) == Tick(40, 0, TickKind.GRANT)


def test_report_request_is_a_tick_of_its_own_kind():
    assert decode_tick(encode_report_request())[2] == TickKind.REPORT


@given(st.integers(0, 2**63), messages_st, st.booleans())
def test_answer_mark_keeps_everything_else_of_the_done(step, messages, on_peers):
    block = encode_messages(messages)
    data = encode_done(step, len(messages), block, on_peers=on_peers)
    answer = as_answer(data)
    assert done_is_answer(answer) and not done_is_answer(data)
    assert done_on_peers(answer) is on_peers
    assert decode_done(answer) == decode_done(data)


@pytest.mark.parametrize("kind", [8, 16, 255])
@pytest.mark.parametrize("done", [Done(3, 0), Done(3, 1, encode_messages([(0, "a", b"p")]))])
def test_done_with_unknown_kind_bits_is_a_schema_error(kind, done):
    with pytest.raises(SchemaError):
        Done.decode(_with_byte(done.encode(), 1, kind))


def test_join_round_trip():
    request = JoinRequest("quad1", ("state/quad1",), ("mav/1/in",), 42, "host")
    assert JoinRequest.decode(request.encode()) == request
    reply = JoinReply(False, "nope")
    assert JoinReply.decode(reply.encode()) == reply


@pytest.mark.parametrize(
    "data",
    [b"", b"\x01", b"\x02" + b"\0" * 30, Tick(1, 2).encode() + b"x", Tick(1, 2).encode()[:-1]],
)
def test_bad_tick_is_a_schema_error(data):
    with pytest.raises(SchemaError):
        Tick.decode(data)


def _with_byte(data: bytes, index: int, value: int) -> bytes:
    return data[:index] + bytes([value]) + data[index + 1 :]


@pytest.mark.parametrize(
    "data",
    # header-only ticks take a fast path in decoding; it must reject what the full one does
    [_with_byte(Tick(1, 2).encode(), 0, 2), _with_byte(Tick(1, 2).encode(), 1, 7),
     _with_byte(Tick(1, 2).encode(), 18, 1)],
)
def test_bad_header_only_tick_is_a_schema_error(data):
    assert len(data) == len(Tick(1, 2).encode())
    with pytest.raises(SchemaError):
        Tick.decode(data)


@pytest.mark.parametrize(
    "data",
    # header-only dones take a fast path too
    [b"", Done(3, 0).encode()[:-1], Done(3, 0).encode() + b"x",
     _with_byte(Done(3, 0).encode(), 0, 2), _with_byte(Done(3, 0).encode(), 14, 1),
     _with_byte(Done(3, 0).encode(), 18, 1)],
)
def test_bad_done_is_a_schema_error(data):
    with pytest.raises(SchemaError):
        Done.decode(data)


@given(messages_st, st.sets(st.sampled_from(["a", "b1", "state", "net", "rx", "x-y"])))
def test_message_block_decodes_only_the_wanted_keys_in_order(messages, first_chunks):
    wanted = lambda key: key.split("/")[0] in first_chunks  # noqa: E731
    decoded = decode_messages("sender", encode_messages(messages), len(messages), wanted)
    assert [(m.seq, m.key, m.payload) for m in decoded] == [m for m in messages if wanted(m[1])]


def test_skipped_messages_are_still_checked():
    block = encode_messages([(0, "a/b", b"payload"), (1, "c", b"x")])
    nothing = lambda key: False  # noqa: E731
    assert decode_messages("s", block, 2, nothing) == []
    with pytest.raises(SchemaError):
        decode_messages("s", block[:-2], 2, nothing)
    with pytest.raises(SchemaError):
        decode_messages("s", block + b"zz", 2, nothing)


def test_truncated_message_block_is_a_schema_error():
    block = encode_messages([(0, "a/b", b"payload")])
    with pytest.raises(SchemaError):
        decode_messages("s", block[:-2], 1)
    with pytest.raises(SchemaError):
        decode_messages("s", block + b"zz", 1)


def test_run_keys_are_prefixed_and_validated():
    keys = RunKeys("abc123")
    assert keys.tick == "sg/abc123/clock/tick"
    assert keys.done("quad1") == "sg/abc123/clock/done/quad1"
    assert keys.data("state/quad1") == "sg/abc123/state/quad1"
    with pytest.raises(ValueError):
        RunKeys("a/b")
    for bad in ("", "/state", "state/", "a//b", "clock/tick"):
        with pytest.raises(ValueError):
            validate_relative_key(bad)


finite = st.floats(-1e6, 1e6, allow_nan=False)
vec3 = st.lists(finite, min_size=3, max_size=3)


@given(vec3, vec3, st.booleans(), st.booleans(), st.integers(0, 255), st.one_of(st.none(), vec3))
def test_state_round_trip(position, velocity, armed, on_ground, sysid, load):
    import numpy as np

    from bridge.schemas.state import BodyKind, BodyState

    state = BodyState(
        BodyKind.QUADROTOR, 123456, np.array(position), np.array(velocity),
        np.array([0.5, 0.5, 0.5, 0.5]), np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.0, 1.0]),
        armed, on_ground, sysid,
        load_position=None if load is None else np.array(load),
        load_velocity=None if load is None else np.array(velocity),
        load_mode=-1 if load is None else 2, cable_tension_n=1.74 if load else 0.0,
    )
    again = BodyState.decode(state.encode())
    assert again.kind == state.kind and again.t_us == state.t_us
    assert (again.armed, again.on_ground, again.system_id) == (armed, on_ground, sysid)
    np.testing.assert_array_equal(again.position, position)
    np.testing.assert_array_equal(again.velocity, velocity)
    np.testing.assert_array_equal(again.attitude_q, state.attitude_q)
    assert again.has_load == (load is not None)
    if load is not None:
        np.testing.assert_array_equal(again.load_position, load)
        assert again.load_mode == 2 and again.cable_tension_n == 1.74


def test_bad_state_is_a_schema_error():
    from bridge.schemas.state import BodyKind, BodyState

    good = BodyState(BodyKind.SENSOR, 0).encode()
    for bad in (good[:-1], b"\x09" + good[1:], good[:1] + b"\x63" + good[2:]):
        with pytest.raises(SchemaError):
            BodyState.decode(bad)
