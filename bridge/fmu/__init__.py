"""FMI co-simulation on the bus (docs/fmi.md).

``module = "bridge.fmu"`` in a scenario runs an FMI 2.0 co-simulation FMU as a participant
(:mod:`bridge.fmu.participant`); ``skyground fmu check`` validates an FMU
(:mod:`bridge.fmu.cli`).
"""

from bridge.fmu.participant import FmuParticipant, Params, create

__all__ = ["FmuParticipant", "Params", "create"]
