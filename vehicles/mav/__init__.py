"""MAVLink 2 codec of skyground vehicles: PX4-SITL-like endpoints over in-memory buffers.

No sockets and no zenoh here: ``bridge/`` moves the frames :meth:`VehicleEndpoint.drain`
returns to ``mav/<sysid>/out`` and UDP, and hands received bytes to
:meth:`VehicleEndpoint.receive`.
"""

from vehicles.mav.config import EndpointConfig, HomeConfig, SigningConfig, load_endpoint_config
from vehicles.mav.endpoint import VehicleEndpoint
from vehicles.mav.outbox import EndpointCounters
from vehicles.mav.px4_modes import FlightMode, decode_custom_mode, encode_custom_mode
from vehicles.mav.tlog import TlogWriter, tlog_record
from vehicles.mav.types import VehicleCommand, VehicleSnapshot

__all__ = [
    "EndpointConfig", "EndpointCounters", "FlightMode", "HomeConfig", "SigningConfig",
    "TlogWriter", "VehicleCommand", "VehicleEndpoint", "VehicleSnapshot", "decode_custom_mode",
    "encode_custom_mode", "load_endpoint_config", "tlog_record",
]
