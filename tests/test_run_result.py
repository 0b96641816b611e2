"""The one-line result of a run: each kind of mission says its outcome, from its summary entry."""

from __future__ import annotations

from bridge.run_result import run_result


def _summary(completed=True, **participants):
    return {"completed": completed, "participants": participants}


def test_lift_says_when_it_lifted_or_that_it_did_not():
    assert run_result(_summary(lift={"lifted": True, "t_lifted_s": 11.49})) == "lifted at 11.49 s"
    assert run_result(_summary(lift={"lifted": False, "t_lifted_s": None})) == "not lifted"


def test_an_unfinished_run_says_so_after_what_it_reached():
    said = run_result(_summary(False, lift={"lifted": False, "t_lifted_s": None}))
    assert said == "not lifted; did not complete"
    assert run_result(_summary(False, a={"module": "x"})) == "did not complete"
    assert run_result(_summary(a={"module": "x"})) == "completed"


def test_datamule_tracking_and_relays_say_their_headline():
    mule = {"upload": {"complete": True, "bytes_delivered": 50_000_000, "bytes_expected": 50_000_000,
                       "completed_s": 80.0, "completed_after_search_start_s": 74.2}}
    assert run_result(_summary(mule=mule)) == "50 MB uploaded 74.2 s into the search"
    mule["upload"].update(complete=False, bytes_delivered=12_500_000)
    assert run_result(_summary(mule=mule)) == "upload not complete (12.5 of 50 MB)"
    mule["upload"].update(bytes_delivered=0, bytes_expected=None, completed_s=None,
                          completed_after_search_start_s=None)  # stopped before the request
    assert run_result(_summary(False, mule=mule)) == "upload not started (0 MB received); did not complete"
    assert run_result(_summary(track={"stays_in_cone": True, "t_s": 3.5})) == \
        "transmitter in the connectivity cone from 3.5 s"
    assert run_result(_summary(track={"stays_in_cone": False, "t_s": None})) == \
        "transmitter never stays in the connectivity cone"
    monitor = {"all_targets_sensed": False, "targets": {"T1": {"first_sensed_s": 20.2},
                                                        "T2": {"first_sensed_s": None}},
               "max_relay_sensor_distance_m": 0.71}
    team = {"c_mean": 0.8391, "connected_fraction": 0.62}
    assert run_result(_summary(monitor=monitor, team=team)) == (
        "1 of 2 targets sensed, relay-sensor distance <= 0.71 m; "
        "connectivity c mean 0.839, all connected 62 % of the time")


def test_a_probe_that_only_sent_stays_quiet_and_its_receiver_speaks():
    said = run_result(_summary(a_probe={"node": "a", "sent": 800, "received": 0, "intact": 0},
                               b_probe={"node": "b", "sent": 0, "received": 1, "intact": 1}))
    assert said == "b received 1 payload (1 intact)"


def test_an_entry_a_reader_cannot_read_does_not_lose_the_line():
    said = run_result(_summary(mule={"upload": {"complete": True}}, lift={"lifted": True, "t_lifted_s": 9.5}))
    assert said == "lifted at 9.5 s"  # the broken mule entry is skipped, the lift's still said
