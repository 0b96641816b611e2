"""The Foxglove channels of a run: one definition for ``run.mcap`` and for the live view.

:class:`FoxgloveView` turns the bus messages of a step into :class:`ViewMessage` s, each on
a :class:`Channel` that carries its real schema; :class:`bridge.recording.McapRecorder`
writes them into ``run.mcap`` and :class:`bridge.live_view.LiveView` serves them over the
Foxglove WebSocket protocol, so the file and the live view hold the same channels.

Channels
--------
``/bus/<key>`` (``json``, JSON Schema ``skyground.<Payload>``)
    Every data message but MAVLink, decoded by its schema (:mod:`bridge.schemas`) to JSON:
    numbers and arrays as they are (non-finite floats as null), enums as their integer,
    bytes (a mission payload, a datagram) as base64. The JSON Schema is derived from the
    payload's wire declaration (:func:`wire_json_schema`), so it cannot drift from the codec.
    ``mission/<p>/state`` (:mod:`bridge.schemas.mission_state`), ``mission/coalition``
    and ``mission/<p>/start`` have their own schemas; a key of no known family is
    ``skyground.RawPayload`` (size and base64).
``/mavlink/<sysid>/<out|in|udp_in>/<MESSAGE>`` (``json``, JSON Schema ``mavlink.<MESSAGE>``)
    The MAVLink 2 frames of ``mav/<sysid>/out`` (from the vehicle), ``mav/<sysid>/in``
    (to it, on the bus) and ``mav/<sysid>/in/udp`` (from ground tools), decoded by
    pymavlink's common dialect: one channel per vehicle, direction and message type, so
    that each channel's schema is that message's exact fields (unit in the description).
    Each message also has ``header`` (system id, component id, sequence).
``/tf`` (``foxglove.FrameTransform``), ``/pose/<body>`` (``foxglove.PoseInFrame``)
    Each body's pose from ``state/<body>``: frame ``world`` is ENU, the body frame FLU.
``/scene`` (``foxglove.SceneUpdate``)
    The bodies (a 0.3 m box; a quadrotor's load a 0.1 m sphere, its cable a line), the
    links of the connectivity graph (3.22) coloured by their RSS (red at the threshold v
    of Table 3.1, -70 dBW, green from -40 dBW), the optical links coloured by SNR, and
    the points missions publish in their state (lift: the reference position; relays:
    each relay's q_ref, the targets) and the obstacles (their edges and top face).

Foxglove's own types are protobuf, built and described by ``foxglove-sdk``
(``foxglove.messages``); everything else is JSON with a JSON Schema.

Time: every message is stamped in sim time on the epoch of the vehicles' ``.tlog``
(2024-01-01T00:00:00Z + sim time, unless the scenario sets ``mavlink.epoch_us``): a
message of a bus key at the step that received it, a pose or a scene at the time of the
state it shows. The same seed gives the same messages.
"""

from __future__ import annotations

import base64
import dataclasses
import enum
import json
import logging
import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any, NamedTuple

import foxglove.messages as fox
import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from bridge.inbox import Router
from bridge.schemas import coalition as coalition_schema, hook as hook_schema, keys, mission_state, team as team_schema
from bridge.schemas.clock import Message
from bridge.schemas.codec import SchemaError
from bridge.schemas.fmu import FmuOutputs
from bridge.schemas.mocap import MocapSample
from bridge.schemas.net import GimbalReport, GraphReport, OpticalReport, PayloadRx, PayloadTx, RssReport
from bridge.schemas.state import BodyKind, BodyState
from bridge.schemas.udp import UdpDatagram, UdpPeers
from bridge.schemas.wire_arrays import Array, Nested, Records
from bridge.schemas.wire_types import Bit, Rest, Scalar, Text, TextList

log = logging.getLogger(__name__)

SCENE_TOPIC = "/scene"
TF_TOPIC = "/tf"
WORLD_FRAME = "world"
BODY_SIZE_M = 0.3
LOAD_SIZE_M = 0.1
POINT_SIZE_M = 0.08
LINK_WEAK_RSS_DBW = -70.0  # v of (3.22), Table 3.1: red
LINK_STRONG_RSS_DBW = -40.0  # 30 dB above it: green
OPTICAL_WEAK_SNR_DB = 0.0
OPTICAL_STRONG_SNR_DB = 30.0


class Channel(NamedTuple):
    """One channel: its topic, its schema (name, encoding, data) and its message encoding."""

    topic: str
    schema_name: str
    schema_encoding: str  # "protobuf" or "jsonschema"
    schema_data: bytes
    message_encoding: str  # "protobuf" or "json"


class ViewMessage(NamedTuple):
    """A message of a channel at sim time ``t_us`` (µs from sim time 0)."""

    channel: Channel
    t_us: int
    data: bytes


def epoch_ns(epoch_us: int, t_us: int) -> int:
    """Log time of sim time ``t_us``: ns since the Unix epoch, sim time 0 at ``epoch_us``."""
    return (int(epoch_us) + int(t_us)) * 1000


# -- JSON Schemas -------------------------------------------------------------------------
_FLOAT = {"type": ["number", "null"]}
_INTEGER = {"type": "integer"}
_BYTES = {"type": "string", "contentEncoding": "base64"}


def _array_schema(item: Array) -> dict:
    kind = item.dtype.kind
    element = {"type": "boolean"} if item.as_type is bool or kind == "b" else _FLOAT if kind == "f" else _INTEGER
    schema = element
    for n in reversed(item.shape):
        schema = {"type": "array", "items": schema}
        if isinstance(n, int):
            schema.update(minItems=n, maxItems=n)
    return {"anyOf": [schema, {"type": "null"}]} if item.present else schema


def _item_schema(item: Any) -> dict:
    if isinstance(item, Bit):
        return {"type": "boolean"}
    if isinstance(item, Records):
        return {"type": "array", "items": _object_schema(item.cls)}
    if isinstance(item, Nested):
        return _object_schema(item.cls)
    if isinstance(item, Array):
        return _array_schema(item)
    if isinstance(item, TextList):
        return {"type": "array", "items": {"type": "string"}}
    if isinstance(item, Text):
        return {"type": "string"}
    if isinstance(item, Rest):
        return _BYTES
    if isinstance(item, Scalar):
        if item.code == "?":
            return {"type": "boolean"}
        if item.code in "fd":
            return _FLOAT
        if item.code == "4s":
            return {"type": "string", "format": "ipv4"}
        return _INTEGER
    raise TypeError(f"no JSON Schema for wire item {item!r}")


def _object_schema(cls: type) -> dict:
    fields = dataclasses.fields(cls)
    return {"type": "object", "properties": {f.name: _item_schema(f.metadata["wire"]) for f in fields},
            "required": [f.name for f in fields], "additionalProperties": False}


def wire_json_schema(cls: type) -> dict:
    """The JSON Schema of the JSON form (:func:`plain`) of payload ``cls`` of :mod:`bridge.schemas.codec`."""
    doc = (cls.__doc__ or "").strip().splitlines()
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": f"skyground.{cls.__name__}",
            "description": doc[0] if doc else cls.__name__, **_object_schema(cls)}


_MAVLINK_TYPES = {"float": _FLOAT, "double": _FLOAT}
_HEADER = {"type": "object", "additionalProperties": False, "required": ["system_id", "component_id", "sequence"],
           "properties": {"system_id": _INTEGER, "component_id": _INTEGER, "sequence": _INTEGER}}


def mavlink_json_schema(cls: type) -> dict:
    """The JSON Schema of a pymavlink message class's JSON form (:func:`mavlink_json`)."""
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
    units = getattr(cls, "fieldunits_by_name", {})
    properties = {"mavpackettype": {"const": cls.msgname}, "header": _HEADER}
    for name, ctype in zip(cls.fieldnames, cls.fieldtypes):
        element = _MAVLINK_TYPES.get(ctype, _INTEGER)
        n = lengths[name]
        if ctype == "char":
            schema = {"type": "string"}
        elif n:
            schema = {"type": "array", "items": element, "maxItems": n}
        else:
            schema = dict(element)
        if name in units:
            schema["description"] = units[name]
        properties[name] = schema
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": f"mavlink.{cls.msgname}",
            "description": f"MAVLink 2 {cls.msgname} (common dialect, decoded by pymavlink)",
            "type": "object", "properties": properties, "required": list(properties), "additionalProperties": False}


RAW_PAYLOAD_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema", "title": "skyground.RawPayload",
    "description": "payload of a key with no schema, or one its schema refused: its size and bytes",
    "type": "object", "additionalProperties": False, "required": ["size_bytes", "base64"],
    "properties": {"size_bytes": _INTEGER, "base64": _BYTES}}
MISSION_START_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema", "title": "skyground.MissionStart",
    "description": "the bus time, µs, a mission gives others the go at (key mission/<participant>/start)",
    "type": "object", "additionalProperties": False, "required": ["start_us"],
    "properties": {"start_us": _INTEGER}}


# -- JSON forms ---------------------------------------------------------------------------
_AS_IS = (int, str, bool, type(None))  # exact types: an IntEnum is an int but goes by its value
_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


def plain(value: Any) -> Any:
    """JSON form of a decoded payload: see the module docstring (``/bus/<key>``)."""
    kind = type(value)
    if kind in _AS_IS:
        return value
    if kind is float:
        return value if math.isfinite(value) else None
    if kind is np.ndarray:
        if value.dtype.kind != "f" or np.isfinite(value).all():  # the common case, in one call
            return value.tolist()
        return plain(value.tolist())
    if kind in (list, tuple):
        return [plain(v) for v in value]
    names = _FIELD_NAMES.get(kind)
    if names is None and dataclasses.is_dataclass(value):
        names = _FIELD_NAMES[kind] = tuple(f.name for f in dataclasses.fields(value))
    if names is not None:
        return {name: plain(getattr(value, name)) for name in names}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, (bytes, bytearray, memoryview)):
        return base64.b64encode(bytes(value)).decode()
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def mavlink_json(message: mavlink.MAVLink_message) -> dict:
    """A pymavlink message as JSON: its fields (non-finite floats as null) and ``header``."""
    out = {"mavpackettype": message.get_type(),
           "header": {"system_id": message.get_srcSystem(), "component_id": message.get_srcComponent(),
                      "sequence": message.get_seq()}}
    for name in message.fieldnames:
        value = getattr(message, name)
        if isinstance(value, bytes):  # a char field pymavlink could not decode as text
            value = value.decode("latin-1")
        out[name] = plain(value)
    return out


def _json_bytes(value: Any) -> bytes:
    return json.dumps(value, separators=(",", ":"), allow_nan=False, sort_keys=True).encode()


def _json_channel(topic: str, schema: Mapping) -> Channel:
    return Channel(topic, str(schema["title"]), "jsonschema", _json_bytes(schema), "json")


def _foxglove_channel(topic: str, message_type: type) -> Channel:
    schema = message_type.get_schema()
    return Channel(topic, schema.name, schema.encoding, bytes(schema.data), "protobuf")


class _Family(NamedTuple):
    """How the messages of a key family become JSON: ``decode`` (None: MAVLink frames) and the schema."""

    decode: Callable[[bytes], Any] | None
    schema: Mapping


# the payload class of each key family declared through bridge.schemas.codec
_PAYLOADS = {
    keys.mav_in_udp.any: UdpDatagram,
    keys.mav_udp_peers.any: UdpPeers,
    keys.state.any: BodyState,
    keys.mocap.any: MocapSample,
    keys.rss_key.any: RssReport,
    keys.optical_key.any: OpticalReport,
    keys.GRAPH_KEY: GraphReport,
    keys.tx_key.any: PayloadTx,
    keys.rx_key.any: PayloadRx,
    keys.gimbal_key.any: GimbalReport,
    keys.fmu_key.any: FmuOutputs,
}
# key family -> its _Family; the first match decides (the UDP families before mav/*/in)
_FAMILIES: dict[str, _Family] = {
    **{pattern: _Family(cls.decode, wire_json_schema(cls)) for pattern, cls in _PAYLOADS.items()},
    keys.mav_out.any: _Family(None, {}),  # one schema per message type: mavlink_json_schema
    keys.mav_in.any: _Family(None, {}),
    keys.mission_state_key.any: _Family(mission_state.MissionState.decode, mission_state.JSON_SCHEMA),
    keys.COALITION_KEY: _Family(coalition_schema.CoalitionAssignment.decode, coalition_schema.JSON_SCHEMA),
    keys.ROLES_KEY: _Family(team_schema.RoleAssignment.decode, team_schema.JSON_SCHEMA_ROLES),
    keys.phase_key.any: _Family(team_schema.PhaseEvent.decode, team_schema.JSON_SCHEMA_PHASE),
    keys.hook_key.any: _Family(hook_schema.HookReport.decode, hook_schema.JSON_SCHEMA),
    keys.start_key.any: _Family(lambda payload: {"start_us": int(bytes(payload).decode())}, MISSION_START_SCHEMA),
}


def _mix(weak: float, strong: float, value: float) -> fox.Color:
    """Red at ``weak`` and below, green at ``strong`` and above, yellow half-way."""
    s = 0.5 if not math.isfinite(value) else min(max((value - weak) / (strong - weak), 0.0), 1.0)
    return fox.Color(r=min(1.0, 2.0 * (1.0 - s)), g=min(1.0, 2.0 * s), b=0.1, a=1.0)


def _stamp(t_us: int, epoch_us: int) -> fox.Timestamp:
    ns = epoch_ns(epoch_us, t_us)
    return fox.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _vector(v) -> fox.Vector3:
    return fox.Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _point(v) -> fox.Point3:
    return fox.Point3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _quaternion(q_wxyz) -> fox.Quaternion:
    return fox.Quaternion(x=float(q_wxyz[1]), y=float(q_wxyz[2]), z=float(q_wxyz[3]), w=float(q_wxyz[0]))


def _pose(position, q_wxyz=(1.0, 0.0, 0.0, 0.0)) -> fox.Pose:
    return fox.Pose(position=_vector(position), orientation=_quaternion(q_wxyz))


_BODY_COLOURS = {BodyKind.QUADROTOR: fox.Color(r=0.2, g=0.4, b=0.9, a=1.0)}
_OTHER_BODY = fox.Color(r=0.5, g=0.5, b=0.5, a=1.0)
_LOAD = fox.Color(r=0.9, g=0.5, b=0.1, a=1.0)
_CABLE = fox.Color(r=0.1, g=0.1, b=0.1, a=1.0)
_TARGET = fox.Color(r=0.1, g=0.8, b=0.3, a=0.6)
_LABEL = fox.Color(r=1.0, g=1.0, b=1.0, a=1.0)
_OBSTACLE = fox.Color(r=0.55, g=0.45, b=0.35, a=0.6)
_OBSTACLE_EDGE = fox.Color(r=0.3, g=0.25, b=0.2, a=1.0)


class FoxgloveView:
    """Turns a run's bus messages into the Foxglove channels' messages (see the module docstring).

    Parameters
    ----------
    epoch_us : int
        Unix time of sim time 0, µs (the vehicles' ``.tlog`` epoch); the stamps inside
        Foxglove messages are on it (a :class:`ViewMessage` carries sim time).
    """

    def __init__(self, epoch_us: int) -> None:
        self.epoch_us = epoch_us
        self._router = Router(_FAMILIES)
        self._channels: dict[str, Channel] = {}
        self._mavlink_parsers: dict[str, mavlink.MAVLink] = {}
        self._positions: dict[str, np.ndarray] = {}  # last known body positions (link lines)
        self._pair_rss: dict[tuple[str, str], float] = {}  # (rx, tx) -> RSS, dBW
        self._tf = _foxglove_channel(TF_TOPIC, fox.FrameTransform)
        self._scene = _foxglove_channel(SCENE_TOPIC, fox.SceneUpdate)

    def _channel(self, topic: str, schema: Mapping) -> Channel:
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._channels[topic] = _json_channel(topic, schema)
        return channel

    def messages(self, t_us: int, messages: Iterable[Message]) -> list[ViewMessage]:
        """The channel messages of ``messages``, received by the step at sim time ``t_us``."""
        out: list[ViewMessage] = []
        for message in messages:
            hit = self._router.route(message.key)
            if hit is None:
                out.append(self._raw(f"/bus/{message.key}", t_us, message.payload))
                continue
            decode, schema = hit[1]
            if decode is None:
                sysid, direction = message.key.split("/")[1:3]
                out += self._mavlink(f"/mavlink/{sysid}/{direction}", message.key, t_us, message.payload)
                continue
            try:
                value = decode(message.payload)
            except (SchemaError, ValueError, UnicodeDecodeError):  # kept as it came, apart
                out.append(self._raw(f"/unreadable/{message.key}", t_us, message.payload))
                continue
            body = value.as_json() if isinstance(value, mission_state.MissionState) else plain(value)
            out.append(ViewMessage(self._channel(f"/bus/{message.key}", schema), t_us, _json_bytes(body)))
            out += self._derived(message.key, t_us, value)
        return out

    def _raw(self, topic: str, t_us: int, payload: bytes) -> ViewMessage:
        body = {"size_bytes": len(payload), "base64": base64.b64encode(bytes(payload)).decode()}
        return ViewMessage(self._channel(topic, RAW_PAYLOAD_SCHEMA), t_us, _json_bytes(body))

    def _mavlink(self, prefix: str, key: str, t_us: int, frames: bytes) -> list[ViewMessage]:
        parser = self._mavlink_parsers.get(key)
        if parser is None:
            parser = self._mavlink_parsers[key] = mavlink.MAVLink(None, 0, 0)
            parser.robust_parsing = True  # a bad frame comes back as BAD_DATA, not an exception
        try:
            messages = parser.parse_buffer(bytes(frames)) or []
        except Exception:  # pymavlink raises odd errors on pathological input: keep the bytes
            log.exception("MAVLink parser failure on %s", key)
            messages = None
        finally:  # bus samples carry whole frames: nothing is kept for the next one (as vehicles.mav.codec)
            parser.buf, parser.buf_index = bytearray(), 0
            parser.expected_length = mavlink.HEADER_LEN_V1 + 2
        if messages is None:
            return [self._raw(f"/unreadable/{key}", t_us, frames)]
        out = []
        for m in messages:
            if m.get_type() == "BAD_DATA":
                out.append(self._raw(f"/unreadable/{key}", t_us, bytes(m.get_msgbuf())))
                continue
            topic = f"{prefix}/{m.get_type()}"
            channel = self._channels.get(topic) or self._channel(topic, mavlink_json_schema(type(m)))
            out.append(ViewMessage(channel, t_us, _json_bytes(mavlink_json(m))))
        return out

    def _derived(self, key: str, t_us: int, value: Any) -> list[ViewMessage]:
        if isinstance(value, BodyState):
            return self._body(key.split("/", 1)[1], value)
        if isinstance(value, UdpDatagram):
            sysid = key.split("/")[1]
            return self._mavlink(f"/mavlink/{sysid}/udp_in", key, t_us, value.data)
        if isinstance(value, RssReport):
            for neighbour, rss in zip(value.neighbours, value.pair_rss.tolist()):
                self._pair_rss[(value.node, neighbour)] = rss
        elif isinstance(value, GraphReport):
            return [self._scene_message(value.t_us, [self._links(value)])]
        elif isinstance(value, OpticalReport):
            return [self._scene_message(value.t_us, [self._optical(value)])]
        elif isinstance(value, mission_state.MissionState):
            return [self._scene_message(value.t_us, self._targets(key.split("/")[1], value))]
        return []

    def _scene_message(self, t_us: int, entities: list) -> ViewMessage:
        return ViewMessage(self._scene, t_us, fox.SceneUpdate(entities=entities).encode())

    def _entity(self, t_us: int, entity_id: str, **primitives) -> fox.SceneEntity:
        return fox.SceneEntity(timestamp=_stamp(t_us, self.epoch_us), frame_id=WORLD_FRAME, id=entity_id,
                               **primitives)

    def _body(self, name: str, state: BodyState) -> list[ViewMessage]:
        stamp = _stamp(state.t_us, self.epoch_us)
        self._positions[name] = state.position
        pose = _pose(state.position, state.attitude_q)
        transform = fox.FrameTransform(timestamp=stamp, parent_frame_id=WORLD_FRAME, child_frame_id=name,
                                       translation=_vector(state.position), rotation=_quaternion(state.attitude_q))
        entities = [self._entity(state.t_us, name, cubes=[fox.CubePrimitive(
            pose=pose, size=_vector([BODY_SIZE_M, BODY_SIZE_M, 0.1]),
            color=_BODY_COLOURS.get(state.kind, _OTHER_BODY))], texts=[self._label(state.position, name)])]
        if state.load_position is not None:
            entities.append(self._entity(
                state.t_us, f"{name}/load",
                spheres=[fox.SpherePrimitive(pose=_pose(state.load_position), size=_vector([LOAD_SIZE_M] * 3),
                                             color=_LOAD)],
                lines=[fox.LinePrimitive(type=fox.LinePrimitiveLineType.LineStrip, thickness=0.01,
                                         points=[_point(state.position), _point(state.load_position)],
                                         color=_CABLE)]))
        pose_channel = self._channels.get(f"/pose/{name}")
        if pose_channel is None:
            pose_channel = self._channels[f"/pose/{name}"] = _foxglove_channel(f"/pose/{name}", fox.PoseInFrame)
        return [ViewMessage(self._tf, state.t_us, transform.encode()),
                ViewMessage(pose_channel, state.t_us,
                            fox.PoseInFrame(timestamp=stamp, frame_id=WORLD_FRAME, pose=pose).encode()),
                self._scene_message(state.t_us, entities)]

    @staticmethod
    def _label(position, text: str) -> fox.TextPrimitive:
        return fox.TextPrimitive(pose=_pose(np.asarray(position) + [0.0, 0.0, 0.15]), billboard=True,
                                 font_size=14.0, scale_invariant=True, color=_LABEL, text=text)

    def _links(self, graph: GraphReport) -> fox.SceneEntity:
        """One line per connected pair of (3.22), coloured by the weaker direction's RSS."""
        points, colours = [], []
        nodes = graph.nodes
        for i in range(len(nodes)):
            for j in range(i + 1, len(nodes)):
                a, b = self._positions.get(nodes[i]), self._positions.get(nodes[j])
                if not graph.matrix[i, j] or a is None or b is None:
                    continue
                rss = min(self._pair_rss.get((nodes[i], nodes[j]), math.inf),
                          self._pair_rss.get((nodes[j], nodes[i]), math.inf))
                colour = _mix(LINK_WEAK_RSS_DBW, LINK_STRONG_RSS_DBW, rss)
                points += [_point(a), _point(b)]
                colours += [colour, colour]
        lines = [fox.LinePrimitive(type=fox.LinePrimitiveLineType.LineList, thickness=0.02, points=points,
                                   colors=colours)] if points else []
        return self._entity(graph.t_us, keys.GRAPH_KEY, lines=lines)

    def _optical(self, report: OpticalReport) -> fox.SceneEntity:
        a, b = self._positions.get(report.tx), self._positions.get(report.rx)
        lines = []
        if report.link and a is not None and b is not None:
            lines = [fox.LinePrimitive(type=fox.LinePrimitiveLineType.LineStrip, thickness=0.015,
                                       points=[_point(a), _point(b)],
                                       color=_mix(OPTICAL_WEAK_SNR_DB, OPTICAL_STRONG_SNR_DB, report.snr_db))]
        return self._entity(report.t_us, keys.optical_key(report.tx, report.rx), lines=lines)

    def _targets(self, participant: str, state: mission_state.MissionState) -> list[fox.SceneEntity]:
        prefix = keys.mission_state_key(participant)
        points = [self._entity(state.t_us, f"{prefix}/{name}",
                               spheres=[fox.SpherePrimitive(pose=_pose(point), size=_vector([POINT_SIZE_M] * 3),
                                                            color=_TARGET)],
                               texts=[self._label(point, f"{participant} {name}")])
                  for name, point in state.points.items()]
        return points + [self._prism(state.t_us, f"{prefix}/{name}", name, prism)
                         for name, prism in state.prisms.items()]

    def _prism(self, t_us: int, entity_id: str, name: str, prism: mission_state.Prism) -> fox.SceneEntity:
        """An obstacle: its edges (a LINE_LIST) and its top face (a triangle fan, convex)."""
        h = prism.height_m
        ring = [(x, y) for x, y in prism.vertices]
        edges = []
        for (x0, y0), (x1, y1) in zip(ring, ring[1:] + ring[:1]):
            edges += [(x0, y0, 0.0), (x1, y1, 0.0), (x0, y0, h), (x1, y1, h), (x0, y0, 0.0), (x0, y0, h)]
        top = [p for i in range(1, len(ring) - 1) for p in ((*ring[0], h), (*ring[i], h), (*ring[i + 1], h))]
        centre = (sum(x for x, _ in ring) / len(ring), sum(y for _, y in ring) / len(ring), h)
        return self._entity(
            t_us, entity_id,
            lines=[fox.LinePrimitive(type=fox.LinePrimitiveLineType.LineList, thickness=0.01,
                                     points=[_point(p) for p in edges], color=_OBSTACLE_EDGE)],
            triangles=[fox.TriangleListPrimitive(points=[_point(p) for p in top], color=_OBSTACLE)],
            texts=[self._label(centre, name)])
