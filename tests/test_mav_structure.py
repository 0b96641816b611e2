"""The autopilot's structure (vehicles/mav): imports without a circle, one owner of the plans
and of the current mission item, and dispatch through the message-type table."""

import ast
import graphlib

import pytest
from pymavlink.dialects.v20 import common as mavlink

from conftest import REPO
from vehicles.mav import VehicleEndpoint, load_endpoint_config
from vehicles.mav.gcs import GroundStation

SYSID = 4
RELATIVE = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def _import_graph() -> dict[str, set[str]]:
    """vehicles.mav module -> the vehicles.mav modules it imports (every import statement)."""
    folder = REPO / "vehicles" / "mav"
    modules = {("vehicles.mav" if p.stem == "__init__" else f"vehicles.mav.{p.stem}"): p
               for p in folder.glob("*.py")}
    graph = {}
    for name, path in modules.items():
        edges = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                edges |= {a.name for a in node.names if a.name in modules}
            elif isinstance(node, ast.ImportFrom) and node.module:
                for alias in node.names:
                    full = f"{node.module}.{alias.name}"
                    edges |= {full} if full in modules else ({node.module} & modules.keys())
        graph[name] = edges - {name}
    return graph


def test_vehicles_mav_has_no_import_circle_and_only_the_package_imports_the_endpoint():
    graph = _import_graph()
    graphlib.TopologicalSorter(graph).prepare()  # raises CycleError on a circle
    importers = sorted(name for name, edges in graph.items() if "vehicles.mav.endpoint" in edges)
    assert importers == ["vehicles.mav"]


def _upload(ep, gcs, count):
    ep.receive(gcs.frame(mavlink.MAVLink_mission_count_message(SYSID, 1, count, 0)), 0, "udp")
    for seq in range(count):
        ep.receive(gcs.frame(mavlink.MAVLink_mission_item_int_message(
            SYSID, 1, seq, RELATIVE, mavlink.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.0, 0.0, 0.0,
            350844000 + 100 * seq, -1066504000, 3.0, 0)), 0, "udp")
    return gcs.parse(ep.drain())


def test_the_navigator_is_the_one_owner_of_the_plan_and_the_current_item():
    ep, gcs = VehicleEndpoint(load_endpoint_config(SYSID, "quadrotor", {})), GroundStation()
    msgs = _upload(ep, gcs, 3)
    assert [m.type for m in msgs if m.get_type() == "MISSION_ACK"] == [mavlink.MAV_MISSION_ACCEPTED]
    assert len(ep.navigator.mission) == 3 and ep.missions.plans is ep.navigator.plans
    assert not {"plans", "current", "mission"} & set(vars(ep.missions))  # the protocol keeps no copy
    assert not {"mission", "mission_current", "navigator"} & set(vars(ep.commander))
    ep.receive(gcs.frame(mavlink.MAVLink_mission_set_current_message(SYSID, 1, 2)), 0, "udp")
    (current,) = [m for m in gcs.parse(ep.drain()) if m.get_type() == "MISSION_CURRENT"]
    assert current.seq == 2 and ep.navigator.current == 2
    ep.navigator.set_current(1)  # what the navigator says is what the protocol reports
    ep.receive(gcs.frame(mavlink.MAVLink_mission_request_int_message(SYSID, 1, 1, 0)), 0, "udp")
    (item,) = [m for m in gcs.parse(ep.drain()) if m.get_type() == "MISSION_ITEM_INT"]
    assert item.current == 1


@pytest.mark.parametrize("kind", ["COMMAND_LONG", "SET_POSITION_TARGET_LOCAL_NED", "MISSION_COUNT",
                                  "PARAM_SET", "TIMESYNC", "HEARTBEAT"])
def test_each_message_type_has_its_handler_in_the_table(kind):
    ep = VehicleEndpoint(load_endpoint_config(SYSID, "quadrotor", {}))
    seen = []
    ep.handlers[kind] = lambda msg, t_us: seen.append(msg.get_type()) or True
    gcs = GroundStation()
    msg = {"COMMAND_LONG": lambda: mavlink.MAVLink_command_long_message(SYSID, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
           "SET_POSITION_TARGET_LOCAL_NED": lambda: mavlink.MAVLink_set_position_target_local_ned_message(
               0, SYSID, 1, 1, 0b110111111000, 0, 0, -1, 0, 0, 0, 0, 0, 0, 0, 0),
           "MISSION_COUNT": lambda: mavlink.MAVLink_mission_count_message(SYSID, 1, 1, 0),
           "PARAM_SET": lambda: mavlink.MAVLink_param_set_message(SYSID, 1, b"MPC_XY_P", 0.9, 9),
           "TIMESYNC": lambda: mavlink.MAVLink_timesync_message(0, 5),
           "HEARTBEAT": lambda: mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)}[kind]()
    ep.receive(gcs.frame(msg), 0, "udp")
    assert seen == [kind] and ep.counters.frames_handled == 1
