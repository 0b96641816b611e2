"""The relay missions' CSV records with fixed columns: a learning relay's and the team monitor's.

(The single-relay monitor's ``<name>.csv`` has a column per body of the scenario, so its
header is built from the scenario: mission.relays.monitor.)
"""

from __future__ import annotations

from bridge.records import column, record


NO_SENSOR = 5
"""``state`` of a call with no sensor in the relay's vicinity ((3.28) gives none; as agent_relay's fifth state)."""
HOLD = 0
"""``action`` of a call that chose none: no sensor near, the relay kept its q_ref."""


@record
class LearningRecord:
    """``<relay>.csv`` of a learning relay (mission.relays.learning_relay): one row per call of Algorithm 3.2."""

    t_s: float = column("sim time of the call", unit="s")
    t: int = column("the learner's iteration t (0 first)")
    state: int = column("state A_rj of (3.28): the antenna with the best aggregate RSS, 1-based; "
                              "5: no sensor in the vicinity")
    rss_dbw: float = column("RSS_rj of (3.28): the best aggregate RSS", unit="dBW")
    reward: float = column("reward rho_j of (3.29): 100 if RSS_rj > v, else 0")
    action: int = column("action u chosen, 1-based; 0: none, the relay held its q_ref")
    q_ref_x_m: float = column("reference position q_ref = q_rj + Delta_l e_u clamped into the workspace, x",
                              unit="m", frame="ENU")
    q_ref_y_m: float = column("reference position q_ref, y", unit="m", frame="ENU")
    tables_combined: int = column("Q-bar tables of other relays combined in this call")


@record
class TeamRecord:
    """``<name>.csv`` of the team monitor (mission.relays.team_monitor, Fig. 3.8): one row every ``every_s``."""

    t_s: float = column("sim time of the channel's graph", unit="s")
    t_after_start_s: float = column("sim time since start_s (the end of the deployment)", unit="s")
    c: float = column("relative connectivity index of (3.24), 0-1")
    sensors_connected: int = column("sensors in the base station's component")
