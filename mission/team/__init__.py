"""The full mission's team side (docs/full-mission.md): participants that take their role
from the planner's :class:`bridge.schemas.team.RoleAssignment` at run time, the run's
timeline of phases and decisions, and its map figure."""
