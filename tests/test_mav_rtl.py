"""Return mode as PX4 flies it: the return-altitude cone (RTL_CONE_ANG, RTL_MIN_DIST),
RTL_DESCEND_ALT, RTL_LAND_DELAY and a rally point's altitude, on the pure endpoint (the
vehicle's ground truth is placed where each phase sends it), and one real flight over UDP:
from 3 m east of home at 2.5 m, Return climbs only to the altitude the cone allows and
lands at home."""

import math
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from conftest import read_summary
from test_gcs_common import GroundStation as UdpStation
from test_gcs_common import custom_main_mode, finish_run, free_ports, read_csv, start_run, write_scenario
from vehicles.mav import FlightMode, VehicleEndpoint, VehicleSnapshot, load_endpoint_config
from vehicles.mav.gcs import GroundStation
from vehicles.mav.mission_protocol import RALLY
from vehicles.mav.rtl import return_altitude
from vehicles.mav.telemetry import geodetic_from_enu

SYSID = 3
PX4_DEFAULTS = {"RTL_RETURN_ALT": 60.0, "RTL_CONE_ANG": 45.0, "RTL_MIN_DIST": 10.0, "NAV_ACC_RAD": 2.0}
STEP_US = 10_000


def _param(**overrides):
    values = {**PX4_DEFAULTS, **overrides}
    return lambda name, default: values.get(name, default)


@pytest.mark.parametrize("here, destination, overrides, expected", [
    ((3.0, 0.0, 2.5), (0.0, 0.0, 0.0), {}, 4.0),  # cone gives 3 m; outside NAV_ACC_RAD at least 2 * 2 m
    ((8.0, 0.0, 2.5), (0.0, 0.0, 0.0), {}, 8.0),  # 45 deg: as high as far
    ((8.0, 0.0, 2.5), (0.0, 0.0, 0.0), {"RTL_CONE_ANG": 25.0}, 8.0 / math.tan(math.radians(25.0))),
    ((12.0, 0.0, 2.5), (0.0, 0.0, 0.0), {}, 60.0),  # beyond RTL_MIN_DIST: RTL_RETURN_ALT
    ((3.0, 0.0, 2.5), (0.0, 0.0, 0.0), {"RTL_CONE_ANG": 0.0}, 60.0),  # no cone
    ((1.0, 0.0, 0.5), (0.0, 0.0, 0.0), {}, 2.0),  # inside NAV_ACC_RAD: twice the distance
    ((3.0, 0.0, 7.0), (0.0, 0.0, 0.0), {}, 7.0),  # never lower than where it is
    ((15.0, 0.0, 3.0), (20.0, 0.0, 8.0), {}, 13.0),  # above the rally point's own altitude
])
def test_return_altitude_follows_px4s_cone(here, destination, overrides, expected):
    altitude = return_altitude(np.array(here), np.array(destination), _param(**overrides))
    assert altitude == pytest.approx(expected, abs=1e-9)


def _at(east, north, up, landed=False):
    return VehicleSnapshot(np.array([east, north, up]), np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]),
                           np.zeros(3), np.array([0.0, 0.0, 9.81]), landed=landed)


class _Flight:
    """An endpoint in Return; the ground truth is moved to each target the navigator gives."""

    def __init__(self, start, rally=None, **params):
        self.ep = VehicleEndpoint(load_endpoint_config(SYSID, "quadrotor", {"params": params}))
        self.gcs, self.t_us = GroundStation(), 0
        if rally is not None:
            self._upload_rally(rally)
        self.ep.update(0, _at(*start))
        self.ep.receive(self.gcs.command_long(SYSID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0, "udp")
        self.ep.receive(self.gcs.command_long(SYSID, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH), 0, "udp")
        assert self.ep.commander.mode is FlightMode.AUTO_RTL
        self.here = np.array(start, dtype=float)

    def _upload_rally(self, point):
        home = self.ep.config.home
        lat, lon, _ = geodetic_from_enu(np.array([point[0], point[1], 0.0]), home)
        msgs = [mavlink.MAVLink_mission_count_message(SYSID, 1, 1, RALLY),
                mavlink.MAVLink_mission_item_int_message(
                    SYSID, 1, 0, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_CMD_NAV_RALLY_POINT, 0, 1,
                    0.0, 0.0, 0.0, 0.0, int(round(lat * 1e7)), int(round(lon * 1e7)), point[2], RALLY)]
        for msg in msgs:
            self.ep.receive(self.gcs.frame(msg), 0, "udp")
        acks = [m for m in self.gcs.parse(self.ep.drain()) if m.get_type() == "MISSION_ACK"]
        assert [a.type for a in acks] == [mavlink.MAV_MISSION_ACCEPTED]

    def step(self, seconds=0.01, landed=False):
        """Advance ``seconds``, the vehicle placed on the navigator's point (x, y and, unless
        landing, z); the targets seen."""
        targets = []
        for _ in range(max(1, round(seconds * 1e6 / STEP_US))):
            self.t_us += STEP_US
            self.ep.update(self.t_us, _at(*self.here, landed=landed))
            target = self.ep.navigator.nav_target
            targets.append(target)
            self.here[:2] = target.position_m[:2]
            if not target.landing:
                self.here[2] = target.position_m[2]
        return targets


def test_return_descends_to_rtl_descend_alt_then_lands_after_rtl_land_delay():
    flight = _Flight((30.0, 0.0, 5.0), RTL_RETURN_ALT=20.0, RTL_DESCEND_ALT=8.0, RTL_LAND_DELAY=3.0)
    targets = flight.step(25.0)
    assert targets[0].position_m[2] == pytest.approx(20.0)  # beyond RTL_MIN_DIST: RTL_RETURN_ALT
    heights = np.array([t.position_m[2] for t in targets])
    assert heights.max() == pytest.approx(20.0)
    descend = int(np.argmax(heights < 20.0))  # the first step over home
    assert heights[descend] == pytest.approx(8.0)  # RTL_DESCEND_ALT above home
    np.testing.assert_allclose(targets[descend].position_m[:2], [0.0, 0.0], atol=1e-9)
    landing = [t.landing for t in targets]
    assert not any(landing[:descend]) and any(landing)
    waited_s = (landing.index(True) - descend) * STEP_US * 1e-6
    assert 3.0 <= waited_s <= 3.0 + 2 * STEP_US * 1e-6  # RTL_LAND_DELAY at 8 m, then the landing
    np.testing.assert_allclose(targets[-1].position_m[:2], [0.0, 0.0], atol=1e-9)
    flight.step(0.1, landed=True)
    assert flight.ep.navigator.finished


def test_rtl_land_delay_minus_one_holds_at_the_descend_altitude():
    flight = _Flight((3.0, 0.0, 2.5), RTL_LAND_DELAY=-1.0)
    targets = flight.step(30.0)
    assert not any(t.landing for t in targets)
    assert targets[-1].position_m == pytest.approx([0.0, 0.0, 4.0])  # the cone's return altitude


def test_return_flies_to_a_rally_point_at_its_own_altitude():
    flight = _Flight((15.0, 0.0, 3.0), rally=(20.0, 0.0, 8.0))
    targets = flight.step(10.0)
    # 5 m from the point, 8 m up: the cone over the point gives 8 + 5 m (home's would give 5 m)
    assert max(t.position_m[2] for t in targets) == pytest.approx(13.0, abs=0.01)  # 1e-7 deg rounding
    assert targets[-1].landing  # RTL_DESCEND_ALT 30 m above the point is higher: it lands from 13 m
    np.testing.assert_allclose(targets[-1].position_m[:2], [20.0, 0.0], atol=0.01)


# --- a real flight over UDP --------------------------------------------------------------
START_EAST_M, TAKEOFF_M = 3.0, 2.5  # near home and low: PX4 would not climb to RTL_RETURN_ALT's 60 m
CONE_ALTITUDE_M = 4.0  # return_altitude for it (the cone's 3 m, raised to 2 * NAV_ACC_RAD)
OVERSHOOT_M = 0.3
PX4_RTL = (4, 5)  # AUTO / RTL


def _wait_text(gcs, words, timeout_s):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        gcs.poll(0.05)
        if any(words in text for text in gcs.statustexts):
            return
    raise AssertionError(f"no {words!r} within {timeout_s} s: {gcs.statustexts}")


@pytest.mark.slow
@pytest.mark.usefixtures("no_leftover_processes")
def test_return_from_3_m_at_2_5_m_stays_under_the_cone_and_lands_at_home(tmp_path):
    ports = free_ports()
    scenario = write_scenario(tmp_path / "rtl.toml", [
        ("quad1", "vehicles.quadrotor_participant",
         {"system_id": 1, "position": [START_EAST_M, 0.0, 0.0], "yaw_deg": 90.0}),
        ("udp", "bridge.mavlink_udp", {"vehicles": [1], **ports.params()}),
    ], duration_s=40.0, rtf=2.0)
    out = tmp_path / "run"
    with UdpStation(ports.gcs_remote) as gcs:
        proc = start_run(scenario, out)
        try:
            gcs.wait_for("HEARTBEAT", 30.0, lambda m: m.get_srcSystem() == 1)
            assert gcs.command(1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0) == 0
            assert gcs.command(1, mavlink.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7) == 0  # MIS_TAKEOFF_ALT 2.5 m
            _wait_text(gcs, "Takeoff complete", 20.0)
            gcs.poll(2.0)
            assert gcs.command(1, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH) == 0
            gcs.wait_for("HEARTBEAT", 5.0, lambda m: (custom_main_mode(m), m.custom_mode >> 24) == PX4_RTL)
            _wait_text(gcs, "Disarmed by landing", 25.0)
        finally:
            rc = finish_run(proc, timeout_s=60.0)
    assert rc == 0, (out.parent / "run.log").read_text()[-2000:]
    rows = read_csv(out / "quad1.csv")
    up = np.array([rows[t]["z_m"] for t in sorted(rows)])
    final = rows[max(rows)]
    print(f"Return from {START_EAST_M} m at {TAKEOFF_M} m: highest {up.max():.3f} m, "
          f"landed at ({final['x_m']:.3f}, {final['y_m']:.3f})")
    assert CONE_ALTITUDE_M - OVERSHOOT_M < up.max() < CONE_ALTITUDE_M + OVERSHOOT_M
    assert math.hypot(final["x_m"], final["y_m"]) < 0.3 and final["z_m"] < 0.05
    vehicle = read_summary(out)["participants"]["quad1"]["vehicles"]["quad1"]
    assert vehicle["mavlink"]["internal_errors"] == 0
