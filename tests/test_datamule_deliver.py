"""The data mule brings a rover's data home (``datamule-deliver``, docs/datamule.md
"Delivering to the base").

Unit tests of the pieces without the bus (the sensor's store accumulating at its rate and
its snapshot, the hand-off, the RF delivery's range gating, retries and acknowledgements),
and one in-process run of the scenario, shortened to 2 s of sensing: the mule waits on the
ground for the rover's ``done``, finds it, uploads, flies home and delivers every byte to
the base, then lands.
"""

from __future__ import annotations

import csv
from types import SimpleNamespace

import pytest

from bridge.inbox import Inbox, Received
from bridge.params import ParamError, parse_params
from bridge.schemas.keys import rx_key
from bridge.schemas.net import Medium, PayloadRx, PayloadTx
from bridge.schemas.team import PhaseEvent, phase_key
from conftest import read_summary, run_cli
from mission.datamule import base_station, datamule_sensor
from mission.datamule.datamule_sensor import CHUNK, SensorStore, encode_request
from mission.datamule.delivery import DeliverySender, decode_ack, decode_chunk, encode_ack, encode_chunk
from mission.kit.handoff import HandOff, StartAfter

STEP_US = 10_000


def _store(**params) -> tuple[SensorStore, list[tuple[str, bytes]]]:
    sent: list[tuple[str, bytes]] = []
    context = SimpleNamespace(params=parse_params(datamule_sensor.Params, {"node": "rover", "mule": "mule", **params}),
                              name="rover_data", seed=1, publish=lambda key, value: sent.append((key, value)))
    return SensorStore(context), sent


def _info(t_us: int):
    return SimpleNamespace(step=t_us // STEP_US, t_us=t_us, dt_us=STEP_US)


def _inbox(pattern: str, *values) -> Inbox:
    return Inbox([Received("x", i, pattern, b"", v, pattern) for i, v in enumerate(values)])


def _request(t_us: int, first: int = 0) -> Inbox:
    return _inbox(rx_key("rover"), PayloadRx(0, "mule", "rover", Medium.OPTICAL, 1, 9, t_us, t_us,
                                             encode_request(first)))


def test_sensor_accumulates_at_its_rate_and_uploads_the_snapshot_of_the_first_request():
    store, sent = _store(data_bytes=1000, data_rate_bps=80_000.0, sensing_s=5.0, chunk_bytes=4000)
    for k in range(301):                                  # 3 s of sensing, from t = 0
        store.step(_info(k * STEP_US), Inbox([]))
    assert store.held_bytes(3_000_000) == 1000 + 30_000   # 80 kbit/s = 10 kB/s for 3 s
    assert store.held_bytes(9_000_000) == 1000 + 50_000   # sensing_s ends it at 5 s
    phases = [PhaseEvent.decode(v) for k, v in sent if k == phase_key("rover_data")]
    assert [(e.phase, e.event, e.t_s) for e in phases] == [("sensor", "started", 0.0)]
    store.step(_info(3_010_000), _request(3_010_000))
    chunks = [PayloadTx.decode(v) for k, v in sent if k == "net/tx/rover"]
    assert sum(c.size_bytes for c in chunks) == 1000 + 30_100 == store.snapshot_bytes
    assert [CHUNK.unpack(c.payload)[1:] for c in chunks] == [(8, 31_100)] * 8
    # a later request re-sends from the same snapshot, not from the grown store
    store.step(_info(4_000_000), _request(4_000_000, first=7))
    again = [PayloadTx.decode(v) for k, v in sent if k == "net/tx/rover"][8:]
    assert [CHUNK.unpack(c.payload) for c in again] == [(7, 8, 31_100)] and again[0].size_bytes == 3100
    for t in range(401, 601):
        store.step(_info(t * STEP_US), Inbox([]))
    phases = [PhaseEvent.decode(v) for k, v in sent if k == phase_key("rover_data")]
    assert (phases[-1].event, phases[-1].t_s, phases[-1].detail) == ("done", 5.0, {"bytes_sensed": 51_000})
    summary = store.finish(_info(6_000_000), Inbox([]))
    assert summary["sensing"]["bytes_left_on_sensor"] == 51_000 - 31_100
    assert summary["position_m"] is None                  # the rover's body is its own participant's


def test_sensing_waits_for_its_start_event_and_an_empty_store_does_not_answer():
    after = {"participant": "lift", "phase": "lift", "event": "done"}
    store, sent = _store(data_bytes=0, data_rate_bps=8000.0, start_after=after)
    store.step(_info(0), _request(0))
    store.step(_info(STEP_US), _inbox(phase_key("lift"), PhaseEvent("lift", "started", 0.0)))
    assert store.sensing_from_us is None and not [k for k, _ in sent if k == "net/tx/rover"]
    store.step(_info(2 * STEP_US), _inbox(phase_key("lift"), PhaseEvent("lift", "done", 0.02)))
    assert store.sensing_from_us == 2 * STEP_US
    assert store.held_bytes(2 * STEP_US + 1_000_000) == 1000


def test_a_store_whose_start_phase_failed_fails_with_its_reason_and_never_senses():
    store, sent = _store(data_bytes=0, data_rate_bps=8000.0, start_after={"participant": "lift", "phase": "lift"})
    failed = PhaseEvent("lift", "failed", 0.01, {"reason": "the gripper grab was refused 3 times"})
    for k, inbox in enumerate((_inbox(phase_key("lift"), failed), Inbox([]),
                               _inbox(phase_key("lift"), PhaseEvent("lift", "done", 0.03)))):
        store.step(_info(k * STEP_US), inbox)
    phases = [PhaseEvent.decode(v) for k, v in sent if k == phase_key("rover_data")]
    assert [(e.phase, e.event, e.t_s, e.detail) for e in phases] == [
        ("sensor", "failed", 0.0, {"reason": "lift failed: the gripper grab was refused 3 times"})]
    assert store.sensing_from_us is None and store.held_bytes(10_000_000) == 0


def test_a_sensor_that_neither_stores_nor_senses_is_refused():
    with pytest.raises(ParamError, match="data_bytes"):
        _store(data_bytes=0)
    with pytest.raises(ParamError, match="sensing_s"):
        _store(sensing_s=5.0)


def test_handoff_starts_only_on_the_awaited_event():
    handoff = HandOff(parse_params(StartAfter, {"participant": "rover_data", "phase": "sensor"}))
    key = phase_key("rover_data")
    assert not handoff.update(0, _inbox(key, PhaseEvent("sensor", "started", 0.0)))
    assert not handoff.update(10, _inbox(key, PhaseEvent("other", "done", 0.0)))
    assert handoff.update(20, _inbox(key, PhaseEvent("sensor", "done", 0.0)))
    assert handoff.started_us == 20 and handoff.update(30, Inbox([]))
    assert HandOff(None).started and HandOff(None).subscribes == {}


def test_handoff_fails_for_good_on_a_failed_of_the_awaited_phase_only():
    handoff = HandOff(parse_params(StartAfter, {"participant": "sensor_data", "phase": "sensor"}))
    key = phase_key("sensor_data")
    assert not handoff.update(0, _inbox(key, PhaseEvent("store", "failed", 0.0, {"reason": "not this phase"})))
    assert handoff.failure == "" and not handoff.settled
    failed = PhaseEvent("sensor", "failed", 0.01, {"reason": "lift failed: nothing in reach"})
    assert not handoff.update(10, _inbox(key, failed))
    assert handoff.failure == "sensor_data failed: lift failed: nothing in reach" and handoff.settled
    assert not handoff.update(20, _inbox(key, PhaseEvent("sensor", "done", 0.02)))  # too late: it failed
    assert handoff.started_us is None and handoff.event is failed
    reasonless = HandOff(parse_params(StartAfter, {"participant": "lift"}))
    reasonless.update(0, _inbox(phase_key("lift"), PhaseEvent("lift", "failed", 0.0)))
    assert reasonless.failure == "lift failed: no reason given"


def _ack(index: int, t_us: int) -> PayloadRx:
    return PayloadRx(0, "base", "mule", Medium.RF, 1, 9, t_us, t_us, encode_ack(index))


def test_delivery_waits_for_range_retries_and_completes_on_the_acknowledgements():
    d = DeliverySender("base", 25_000, 10_000, retry_s=2.0)
    assert d.send(0, in_range=False, first_message_id=0) == []
    chunks = d.send(10_000, in_range=True, first_message_id=5)
    assert [(c.message_id, c.dst, c.medium, c.size_bytes) for c in chunks] == [
        (5, "base", Medium.RF, 10_000), (6, "base", Medium.RF, 10_000), (7, "base", Medium.RF, 5000)]
    assert [decode_chunk(c.payload) for c in chunks] == [(0, 3, 25_000), (1, 3, 25_000), (2, 3, 25_000)]
    assert d.send(20_000, True, 8) == []                  # nothing again before retry_s
    d.receive(_ack(0, 500_000), 500_000)
    d.receive(_ack(0, 510_000), 510_000)                  # counted once
    assert d.bytes_acked == 10_000 and not d.complete
    assert d.send(2_400_000, True, 8) == []               # 2 s after the last ack, not after the hand-off
    again = d.send(2_510_000, True, 8)
    assert [decode_chunk(c.payload)[0] for c in again] == [1, 2]
    d.receive(_ack(1, 2_700_000), 2_700_000)
    d.receive(_ack(2, 2_900_000), 2_900_000)
    assert d.complete and d.bytes_acked == 25_000 and d.delivered_us == 2_900_000 and d.handed == 5
    assert d.send(9_000_000, True, 10) == []


def test_base_counts_each_chunk_once_and_acknowledges_every_one():
    sent: list[tuple[str, bytes]] = []
    context = SimpleNamespace(params=parse_params(base_station.Params, {"node": "base"}), name="base_rx",
                              publish=lambda key, value: sent.append((key, value)))
    base = base_station.BaseStation(context)

    def chunk(index: int, size: int, t_us: int, medium=Medium.RF) -> PayloadRx:
        return PayloadRx(index, "mule", "base", medium, 1, size, t_us - 5000, t_us, encode_chunk(index, 2, 15_000))

    arrivals = [chunk(0, 10_000, 1_000_000), chunk(0, 10_000, 1_200_000), chunk(1, 5000, 1_500_000),
                chunk(1, 5000, 1_600_000, Medium.OPTICAL)]           # not over RF: not the delivery
    for k, rx in enumerate(arrivals):
        base.step(_info(k * STEP_US), _inbox(rx_key("base"), rx))
    acks = [PayloadTx.decode(v) for k, v in sent]
    assert [(a.dst, a.medium, decode_ack(a.payload)) for a in acks] == [("mule", Medium.RF, 0)] * 2 + [
        ("mule", Medium.RF, 1)]
    summary = base.finish(_info(0), Inbox([]))
    assert (summary["bytes_delivered"], summary["t_delivered_s"], summary["duplicate_chunks"]) == (15_000, 1.5, 1)
    assert summary["sources"]["mule"]["first_chunk_s"] == 1.0 and summary["sources"]["mule"]["complete"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("deliver") / "run"
    result = run_cli("run", "datamule-deliver", "--in-process", "--duration", "30", "--out", str(folder),
                     "--set", "rover_data.sensing_s=2.0", "--set", "datamule.plots=false", "--no-progress",
                     timeout=300.0)
    assert result.returncode == 0, result.stderr
    summary = read_summary(folder)
    assert summary["completed"] is True
    return folder, summary["participants"]


@pytest.mark.slow
def test_deliver_run_brings_every_sensed_byte_to_the_base_and_lands(run):
    folder, s = run
    sensed = 64_000 // 8 * 2                              # 64 kbit/s for 2 s
    rover = s["rover_data"]["sensing"]
    assert rover["bytes_sensed"] == rover["snapshot_bytes"] == sensed and rover["ended_s"] == 2.0
    mule, base = s["datamule"], s["base_rx"]
    assert mule["failure_reason"] is None and mule["refused_commands"] == []
    assert mule["upload"]["complete"] and mule["upload"]["bytes_delivered"] == sensed
    d = mule["delivery"]
    assert d["complete"] and d["landed"] and d["bytes_acknowledged"] == sensed
    assert base["bytes_delivered"] == sensed and base["sources"]["mule"]["complete"]
    assert mule["upload"]["completed_s"] <= d["return_started_s"] < base["t_delivered_s"] < 30.0
    links = {(row["src"], row["dst"], row["medium"]): row for row in s["channel"]["links"]}
    assert links[("mule", "base", "rf")]["bytes_delivered"] >= sensed      # carried by the channel
    assert ("rover", "base", "rf") not in links or links[("rover", "base", "rf")]["bytes_delivered"] == 0
    events = [(e["event"], e["t_s"]) for e in mule["phase_events"]]
    assert [e for e, _ in events] == ["started", "done"]
    done = mule["phase_events"][-1]
    assert done["bytes_uploaded"] == done["bytes_delivered"] == sensed
    assert done["t_delivered_s"] == d["t_delivered_s"] >= base["t_delivered_s"]
    # done at the delivery, in the air: a team's planner counts a member that disarms before its done as lost
    rows = list(csv.DictReader((folder / "mule.csv").open()))
    assert done["t_s"] == pytest.approx(d["t_delivered_s"], abs=0.011)
    at_done = next(r for r in rows if float(r["t_s"]) >= done["t_s"])
    assert at_done["armed"] in ("1", "True") and float(at_done["z_m"]) > 0.5
    # the mule landed beside the base, within its radio's 1 m vicinity
    last = rows[-1]
    assert last["armed"] in ("0", "False") and last["on_ground"] in ("1", "True")
    assert ((float(last["x_m"]) + 1.75) ** 2 + (float(last["y_m"]) - 1.75) ** 2) ** 0.5 < 1.0


@pytest.mark.slow
def test_mule_stays_on_the_ground_until_the_rover_is_done_sensing(run):
    folder, s = run
    started = s["datamule"]["started_s"]
    assert s["datamule"]["phase_events"][0]["t_s"] == started
    assert 2.0 <= started <= 2.05                           # the step after the rover's done at 2.0 s
    rows = list(csv.DictReader((folder / "mule.csv").open()))
    before = [r for r in rows if float(r["t_s"]) <= started]
    assert len(before) >= 190
    assert all(float(r["z_m"]) < 0.01 and r["armed"] in ("0", "False") for r in before)
    assert max(float(r["z_m"]) for r in rows) > 1.0        # and then it flew
