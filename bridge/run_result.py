"""The outcome of a finished run in a few words, for the one line ``skyground run`` prints.

Each reader recognises the summary entry of one kind of participant by its keys (the
entries are documented in docs/outputs.md) and says what a user would look for first: did
the load lift, did the relays keep the sensors connected, did the data arrive. A run with
several such participants prints them all, in the scenario's order, joined by ``"; "``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

log = logging.getLogger(__name__)


def _lift(name: str, entry: dict) -> str | None:
    """``mission.lift.participant``."""
    if "lifted" not in entry:
        return None
    if entry["lifted"] and entry.get("t_lifted_s") is not None:
        return f"lifted at {entry['t_lifted_s']:g} s"
    return "not lifted"


def _relays(name: str, entry: dict) -> str | None:
    """``mission.relays.monitor``: targets sensed and the relay-sensor distance bound."""
    if "all_targets_sensed" not in entry:
        return None
    sensed = sum(v["first_sensed_s"] is not None for v in entry["targets"].values())
    words = f"{sensed} of {len(entry['targets'])} targets sensed"
    if "max_relay_sensor_distance_m" in entry:
        words += f", relay-sensor distance <= {entry['max_relay_sensor_distance_m']:g} m"
    return words


def _team(name: str, entry: dict) -> str | None:
    """``mission.relays.team_monitor``: the connectivity index of (3.24)."""
    if "c_mean" not in entry:
        return None
    return f"connectivity c mean {entry['c_mean']:.3f}, all connected {100 * entry['connected_fraction']:.0f} % of the time"


def _tracking(name: str, entry: dict) -> str | None:
    """``mission.datamule.tracking_mission``: when the transmitter stays in the cone over the receiver."""
    if "stays_in_cone" not in entry:
        return None
    if entry["stays_in_cone"]:
        return f"transmitter in the connectivity cone from {entry['t_s']:g} s"
    return "transmitter never stays in the connectivity cone"


def _mule(name: str, entry: dict) -> str | None:
    """``mission.datamule.datamule_mission``: the upload."""
    upload = entry.get("upload")
    if not isinstance(upload, dict) or "complete" not in upload:
        return None
    if upload["complete"]:
        seconds = upload["completed_after_search_start_s"]  # after the start of its search (docs/datamule.md)
        return f"{upload['bytes_delivered'] / 1e6:g} MB uploaded {seconds:g} s into the search"
    if not upload.get("bytes_expected"):  # the sensor never answered the request (or none was made)
        return f"upload not started ({upload['bytes_delivered'] / 1e6:g} MB received)"
    return f"upload not complete ({upload['bytes_delivered'] / 1e6:g} of {upload['bytes_expected'] / 1e6:g} MB)"


def _full_mission(name: str, entry: dict) -> str | None:
    """``mission.team.timeline``: the mission's outcome, re-plans and collisions."""
    if "outcome" not in entry or "collisions" not in entry:
        return None
    replans = entry["replans"]
    words = f"mission {entry['outcome']} ({entry['reason']})"
    if entry["outcome"] == "delivered" and entry.get("t_delivered_s") is not None:
        words = f"mission delivered {entry['bytes_delivered'] / 1e6:g} MB at the base at {entry['t_delivered_s']:g} s"
    return f"{words}, {replans} re-plan{'' if replans == 1 else 's'}, {entry['collisions']} collisions"


def _coalition(name: str, entry: dict) -> str | None:
    """``mission.coalition.planner``."""
    if "members" not in entry or "optimum_cardinality" not in entry:
        return None
    return f"coalition of {len(entry['members'])} ({entry['optimum_cardinality']} at the optimum)"


def _probe(name: str, entry: dict) -> str | None:
    """``channel.probe`` that received anything or was sent to."""
    if "received" not in entry or "intact" not in entry or "node" not in entry:
        return None
    if not entry["received"] and entry.get("sent"):
        return None  # a sender only: its peer's probe tells the story
    n = entry["received"]
    return f"{entry['node']} received {n} payload{'' if n == 1 else 's'} ({entry['intact']} intact)"


_READERS: tuple[Callable[[str, dict], str | None], ...] = (
    _lift, _relays, _team, _tracking, _mule, _full_mission, _coalition, _probe)


def run_result(summary: dict) -> str:
    """The outcome of the run whose ``summary.json`` is ``summary``, in a few words."""
    words = []
    for name, entry in summary["participants"].items():
        if not isinstance(entry, dict):
            continue
        for reader in _READERS:
            try:
                said = reader(name, entry)
            except (KeyError, TypeError, ValueError):  # an entry of another shape: not this reader's
                log.debug("run result: %s does not read %r", reader.__name__, name, exc_info=True)
                continue
            if said is not None:
                words.append(said)
                break
    if not summary["completed"]:
        words.append("did not complete")
    return "; ".join(words) if words else "completed"
