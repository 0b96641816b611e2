"""FMI co-simulation on the bus (docs/fmi.md).

``module = "bridge.fmu"`` in a scenario runs an FMI 2.0 co-simulation FMU as a participant
(:mod:`bridge.fmu.participant`); :mod:`bridge.fmu.build` exports the project's vehicles as
FMUs (``skyground fmu build``).
"""

from bridge.fmu.participant import FmuParticipant, Params, create

__all__ = ["FmuParticipant", "Params", "create"]
