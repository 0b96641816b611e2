"""The team's roles and phase events survive the bus's bytes, and bad bytes are refused."""

import pytest

from bridge.schemas.clock import SchemaError
from bridge.schemas.team import PhaseEvent, Role, RoleAssignment


def _assignment(**change):
    fields = dict(revision=1, t_s=12.5, task="full mission", fleet=("quads-0", "quads-1", "rovers-0"),
                  lost={"quads-1": "battery failsafe: landed"}, members=("quads-0", "rovers-0"), feasible=True,
                  reason="quads-1 lost", roles=(Role("lifter", "lift", "quads-0", {"drop": [1.0, 2.0]}),
                                                Role("sensor", "sensor", "rovers-0")))
    return RoleAssignment(**{**fields, **change})


def test_roles_round_trip_and_lookups():
    message = _assignment()
    back = RoleAssignment.decode(message.encode())
    assert back == message
    assert back.role_of("quads-0").params == {"drop": [1.0, 2.0]}
    assert back.role_of("quads-1") is None
    assert [r.vehicle for r in back.of_kind("sensor")] == ["rovers-0"]


def test_roles_refuses_a_role_outside_the_coalition_and_foreign_bytes():
    bad = _assignment(members=("rovers-0",))
    with pytest.raises(SchemaError, match="outside"):
        RoleAssignment.decode(bad.encode())
    with pytest.raises(SchemaError, match="expected a roles message"):
        RoleAssignment.decode(PhaseEvent("lift", "done", 3.0).encode())
    with pytest.raises(SchemaError, match="not JSON"):
        RoleAssignment.decode(b"\xff")


def test_phase_event_round_trip_and_unknown_event():
    event = PhaseEvent("lift", "done", 31.2, {"placed": [1.0, 0.5, 0.0]})
    assert PhaseEvent.decode(event.encode()) == event
    with pytest.raises(ValueError, match="must be one of"):
        PhaseEvent("lift", "finished", 1.0)
