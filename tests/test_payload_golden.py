"""Wire bytes of every bus payload, pinned: recordings (.tlog/.mcap/CSV) stay byte-identical.

``tests/data/payload_golden.json`` holds the encoding of each instance below as the codec
wrote it before payloads were declared through :mod:`bridge.schemas.codec`. Every payload
must still encode to those bytes and decode from them to an equal value.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from bridge.schemas import clock, fmu, mocap, net, state, udp

GOLDEN = Path(__file__).parent / "data" / "payload_golden.json"


def _instances() -> dict:
    f4 = lambda *v: np.array(v, np.float32)  # noqa: E731
    block = clock.encode_messages([(0, "state/quad1", b"\x01\x02"), (7, "net/tx/a", b"")])
    return {
        "rss_omni": net.RssReport(10_000, "quad1", ("base", "quad2"), f4(-61.5, -70.25).reshape(2, 1),
                                  f4(-61.5, -70.25), np.array([0, 0], np.uint8), np.array([True, False]),
                                  f4(-60.0), -60.0, 0),
        "rss_arms": net.RssReport(2**40 + 3, "q\u00e9", ("b",), f4(-1, -2, -3.5, float("-inf")).reshape(1, 4),
                                  f4(-1), np.array([0], np.uint8), np.array([True]), f4(-1, -2, -3, -4),
                                  float(np.float32(-1.1)), 3),
        "rss_alone": net.RssReport(0, "lone", (), np.zeros((0, 4), np.float32), np.zeros(0, np.float32),
                                   np.zeros(0, np.uint8), np.zeros(0, bool), f4(-200, -200, -200, -200),
                                   -200.0, 0),
        "optical": net.OpticalReport(5, "tx", "rx", 12.5, 0.01, -0.02, 1.5e-6, -58.2, 21.0, 1e7, True, False),
        "optical_dark": net.OpticalReport(6, "a", "b", 3.0, 1.0, 1.2, 0.0, float("-inf"), 0.0, 0.0, False,
                                          True),
        "graph": net.GraphReport(7, ("a", "b", "c"), np.array([[0, 1, 0], [1, 0, 0], [0, 0, 0]], np.uint8),
                                 1, 0.5, np.array([0, 0, 2], np.uint16), 2),
        "graph_empty": net.GraphReport(8, (), np.zeros((0, 0), np.uint8), 0, 0.0, np.zeros(0, np.uint16), 0),
        "tx": net.PayloadTx(9, "quad2", net.Medium.OPTICAL, b"hello", 10_000, False),
        "tx_broadcast": net.PayloadTx(10, net.BROADCAST, net.Medium.RF, b""),
        "rx": net.PayloadRx(11, "a", "b", net.Medium.RF, 2, 5, 20_000, 40_000, b"\x00\xff"),
        "gimbal": net.GimbalReport(12, 0.25, 1.5, net.GimbalFrame.BODY),
        "state": state.BodyState(state.BodyKind.QUADROTOR, 13, np.array([1.0, 2.0, 3.0]),
                                 np.array([0.1, 0.2, 0.3]), np.array([0.5, 0.5, 0.5, 0.5]),
                                 np.array([0.01, 0.02, 0.03]), np.array([0.0, 0.0, -1.0]), True, False, 1),
        "state_load": state.BodyState(state.BodyKind.QUADROTOR, 14, np.array([1.0, 2.0, 3.0]),
                                      load_position=np.array([1.0, 2.0, 1.0]),
                                      load_velocity=np.array([0.0, 0.5, 0.0]), load_mode=2,
                                      cable_tension_n=1.74),
        "state_sensor": state.BodyState(state.BodyKind.SENSOR, 0),
        "mocap": mocap.MocapSample(15, 20_015, np.array([1.0, -2.0, 0.5]), np.array([1.0, 0.0, 0.0, 0.0])),
        "mocap_load": mocap.MocapSample(16, 16, np.zeros(3), np.array([0.5, 0.5, 0.5, 0.5]),
                                        np.array([0.0, 0.0, -1.0])),
        "fmu": fmu.FmuOutputs(17, ("x", "speed_mps", "\u00fcber"), (1.0, -2.5, 3e9)),
        "fmu_empty": fmu.FmuOutputs(18, (), ()),
        "udp_datagram": udp.UdpDatagram(udp.UdpPeer(1, "127.0.0.1", 14550), b"\xfd\x09frame"),
        "udp_peers": udp.UdpPeers((udp.UdpPeer(0, "127.0.0.1", 14550), udp.UdpPeer(1, "10.0.0.2", 65535))),
        "udp_no_peers": udp.UdpPeers(()),
        "tick": clock.Tick(19, 190_000),
        "tick_blocks": clock.Tick(20, 200_000, clock.TickKind.STEP,
                                  (clock.SenderBlock("chan", 2, block), clock.SenderBlock("quad1", 0, b""))),
        "tick_stop": clock.Tick(21, 210_000, clock.TickKind.STOP),
        "done": clock.Done(22),
        "done_block": clock.Done(23, 2, block),
        "done_final": clock.Done(24, 0, b"", True, {"steps": 24, "name": "quad1"}),
    }


def _encode(value) -> bytes:
    return value.encode()


@pytest.fixture(scope="module")
def golden() -> dict:
    return {name: bytes.fromhex(text) for name, text in json.loads(GOLDEN.read_text()).items()}


def test_every_instance_has_golden_bytes(golden):
    assert sorted(golden) == sorted({**_instances(), **_framing()})


@pytest.mark.parametrize("name", sorted(_instances()))
def test_encoding_is_the_pinned_bytes_and_decodes_back(name, golden):
    value = _instances()[name]
    data = _encode(value)
    assert data == golden[name]
    again = type(value).decode(golden[name])
    assert _encode(again) == golden[name]
    if not isinstance(value, (state.BodyState, mocap.MocapSample)):  # these compare by identity
        assert again == value


def _framing() -> dict:
    """Protocol messages built by functions rather than from a payload value."""
    return {"grant": clock.encode_grant(40), "report_request": clock.encode_report_request(),
            "done_on_peers": clock.encode_done(25, 0, b"", on_peers=True)}


@pytest.mark.parametrize("name", sorted(_framing()))
def test_protocol_framing_is_the_pinned_bytes(name, golden):
    assert _framing()[name] == golden[name]


if __name__ == "__main__":  # regenerate: only when a schema's VERSION changes on purpose
    pinned = {**{k: _encode(v) for k, v in _instances().items()}, **_framing()}
    GOLDEN.write_text(json.dumps({k: v.hex() for k, v in sorted(pinned.items())}, indent=1) + "\n")
