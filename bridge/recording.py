"""``--record mcap``: every bus message of a run in ``<run>/run.mcap``, plus Foxglove views.

One participant process records (the first non-external one by name, chosen by the
launcher; every participant is handed every message of the step before, so any one sees
them all) after its done is sent, as its deferred file output: the recording never
changes what is computed or sent, and the run's other files keep their bytes.

Channels
--------
``/bus/<key>``
    Every message as it rode the bus, bytes unchanged, on one channel per key. The schema
    is the module that defines the payload (``bridge.schemas.state``, ``mavlink.v2``, ...),
    its version, and its docstring (the layout) as schema data; the message encoding is
    ``skyground-binary`` (or ``json`` for the JSON schemas). ``log_time`` is the simulated
    time of the step that received it: the step after the one that published it.
``/tf`` (``foxglove.FrameTransform``), ``/pose/<body>`` (``foxglove.PoseInFrame``)
    Each body's pose from ``state/<body>``: frame ``world`` is ENU, the body frame FLU,
    stamped with the state's own time (``t_us``), so ``/pose/quad1`` equals ``quad1.csv``.
``/scene`` (``foxglove.SceneUpdate``)
    Per state: the body (a cube, 0.3 m), its load (a 0.1 m sphere) and the cable (a line);
    per ``net/graph``: one line per connected pair of the connectivity matrix (3.22).
``/plot/<key>`` (JSON)
    The decoded fields of ``state``, ``net/*`` and gimbal messages, numbers and arrays as
    JSON (link rates ``bit_rate_bps``, ``pair_rss``, the graph's ``index``), for Plot panels.

Time stamps are simulated time (ns from sim time 0), never wall time, so the same seed
gives the same file.
"""

from __future__ import annotations

import dataclasses
import enum
import importlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from bridge.schemas.clock import Message
from bridge.schemas.keys import GRAPH_KEY
from bridge.schemas.state import BodyState

RECORD_FILE = "run.mcap"
RECORD_FORMATS = ("mcap",)

# key family (first chunks) -> (schema module, decoder "module:Class" for /plot, or "")
_FAMILIES = (
    (("state",), "bridge.schemas.state", "bridge.schemas.state:BodyState"),
    (("mocap",), "bridge.schemas.mocap", "bridge.schemas.mocap:MocapSample"),
    (("net", "rss"), "bridge.schemas.net", "bridge.schemas.net:RssReport"),
    (("net", "optical"), "bridge.schemas.net", "bridge.schemas.net:OpticalReport"),
    (("net", "graph"), "bridge.schemas.net", "bridge.schemas.net:GraphReport"),
    (("net", "tx"), "bridge.schemas.net", ""),
    (("net", "rx"), "bridge.schemas.net", ""),
    (("mission", "coalition"), "bridge.schemas.coalition", ""),
    (("fmu",), "bridge.schemas.fmu", ""),
)
_FOXGLOVE = {  # minimal JSON Schemas; Foxglove recognises the types by these names
    "foxglove.FrameTransform": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"],
    "foxglove.PoseInFrame": ["timestamp", "frame_id", "pose"],
    "foxglove.SceneUpdate": ["deletions", "entities"],
}
_BODY_SIZE_M = 0.3
_LOAD_SIZE_M = 0.1


def _time(t_us: int) -> dict:
    return {"sec": t_us // 1_000_000, "nsec": (t_us % 1_000_000) * 1000}


def _xyz(v) -> dict:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _quat(q_wxyz) -> dict:
    return {"x": float(q_wxyz[1]), "y": float(q_wxyz[2]), "z": float(q_wxyz[3]), "w": float(q_wxyz[0])}


_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _plain(value: Any) -> Any:
    """JSON-ready form of a decoded schema value; non-finite floats become None."""
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, bytes):
        return len(value)  # payload bytes: their size only
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def _family(key: str) -> tuple[str, str]:
    chunks = tuple(key.split("/"))
    if chunks[0] == "mav":
        if chunks[2:] in (("in", "udp"), ("udp", "peers")):  # a datagram with its sender, a verdict
            return "bridge.schemas.udp", ""
        return "mavlink.v2", ""
    if chunks[0] == "mission" and chunks[-1] == "gimbal":
        return "bridge.schemas.net", "bridge.schemas.net:GimbalReport"
    for prefix, module, decoder in _FAMILIES:
        if chunks[: len(prefix)] == prefix:
            return module, decoder
    return "skyground.raw", ""


class McapRecorder:
    """Write the messages of a run to ``path`` (see the module docstring)."""

    def __init__(self, path: Path) -> None:
        from mcap.writer import CompressionType, Writer  # here: runs without --record never import it

        self._file = open(path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="skyground")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence = 0
        self._decoders: dict[str, Any] = {}
        self.positions: dict[str, np.ndarray] = {}  # last known body positions (graph lines)

    def _schema(self, name: str, encoding: str, data: bytes) -> int:
        if name not in self._schemas:
            self._schemas[name] = self._writer.register_schema(name=name, encoding=encoding, data=data)
        return self._schemas[name]

    def _bus_schema(self, module: str) -> tuple[int, str]:
        if module == "mavlink.v2":
            text = "MAVLink 2 frames (common dialect, pymavlink), as the vehicle sent or received them"
            return self._schema(module, "", text.encode()), "mavlink"
        if module == "skyground.raw":
            return self._schema(module, "", b"payload bytes of a key without a schema module"), "skyground-binary"
        loaded = importlib.import_module(module)
        version = getattr(loaded, "VERSION", 0)
        encoding = "json" if module == "bridge.schemas.coalition" else "skyground-binary"
        return self._schema(f"{module}.v{version}", "", (loaded.__doc__ or "").encode()), encoding

    def _channel(self, topic: str, schema_id: int, encoding: str) -> int:
        if topic not in self._channels:
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding=encoding, schema_id=schema_id)
        return self._channels[topic]

    def _put(self, topic: str, schema_id: int, encoding: str, t_us: int, data: bytes) -> None:
        channel = self._channel(topic, schema_id, encoding)
        t_ns = t_us * 1000
        self._writer.add_message(channel, log_time=t_ns, publish_time=t_ns, data=data, sequence=self._sequence)
        self._sequence += 1

    def _json(self, topic: str, schema_name: str, t_us: int, value: dict) -> None:
        if schema_name in _FOXGLOVE:
            schema = {"title": schema_name, "type": "object",
                      "properties": {k: {} for k in _FOXGLOVE[schema_name]}}
        else:
            schema = {"title": schema_name, "type": "object"}
        schema_id = self._schema(schema_name, "jsonschema", json.dumps(schema, sort_keys=True).encode())
        data = json.dumps(value, separators=(",", ":"), allow_nan=False).encode()
        self._put(topic, schema_id, "json", t_us, data)

    def _decoder(self, spec: str):
        if spec not in self._decoders:
            module, _, name = spec.partition(":")
            self._decoders[spec] = getattr(importlib.import_module(module), name).decode
        return self._decoders[spec]

    def record(self, t_us: int, messages: list[Message]) -> None:
        """Record ``messages``, received by the step at simulated time ``t_us``."""
        for message in messages:
            module, decoder = _family(message.key)
            schema_id, encoding = self._bus_schema(module)
            self._put(f"/bus/{message.key}", schema_id, encoding, t_us, message.payload)
            if not decoder:
                continue
            try:
                value = self._decoder(decoder)(message.payload)
            except ValueError:  # a payload its schema refuses is on /bus/ as it came
                continue
            stamp = getattr(value, "t_us", t_us)
            self._json(f"/plot/{message.key}", decoder.split(":")[1], stamp, _plain(value))
            if isinstance(value, BodyState):
                self._body(message.key.split("/", 1)[1], value)
            elif decoder.endswith(":GraphReport"):
                self._graph(value)

    def _body(self, name: str, state: BodyState) -> None:
        t = _time(state.t_us)
        self.positions[name] = state.position
        self._json("/tf", "foxglove.FrameTransform", state.t_us, {
            "timestamp": t, "parent_frame_id": "world", "child_frame_id": name,
            "translation": _xyz(state.position), "rotation": _quat(state.attitude_q)})
        pose = {"position": _xyz(state.position), "orientation": _quat(state.attitude_q)}
        self._json(f"/pose/{name}", "foxglove.PoseInFrame", state.t_us,
                   {"timestamp": t, "frame_id": "world", "pose": pose})
        entity = _entity(t, name, cubes=[{"pose": pose, "size": _xyz([_BODY_SIZE_M, _BODY_SIZE_M, 0.1]),
                                          "color": {"r": 0.2, "g": 0.4, "b": 0.9, "a": 1.0}}])
        entities = [entity]
        if state.load_position is not None:
            load_pose = {"position": _xyz(state.load_position), "orientation": _IDENTITY}
            entities.append(_entity(t, f"{name}/load", spheres=[{
                "pose": load_pose, "size": _xyz([_LOAD_SIZE_M] * 3),
                "color": {"r": 0.9, "g": 0.5, "b": 0.1, "a": 1.0}}], lines=[_line(
                    [state.position, state.load_position], {"r": 0.1, "g": 0.1, "b": 0.1, "a": 1.0})]))
        self._json("/scene", "foxglove.SceneUpdate", state.t_us, {"deletions": [], "entities": entities})

    def _graph(self, graph) -> None:
        points = []
        n = len(graph.nodes)
        for i in range(n):
            for j in range(i + 1, n):
                a, b = self.positions.get(graph.nodes[i]), self.positions.get(graph.nodes[j])
                if graph.matrix[i, j] and a is not None and b is not None:
                    points += [a, b]
        line = {**_line(points, {"r": 0.1, "g": 0.7, "b": 0.2, "a": 1.0}), "type": 2}  # LINE_LIST
        self._json("/scene", "foxglove.SceneUpdate", graph.t_us, {
            "deletions": [], "entities": [_entity(_time(graph.t_us), GRAPH_KEY, lines=[line] if points else [])]})

    def close(self) -> None:
        if not self._file.closed:
            self._writer.finish()
            self._file.close()


def _line(points, color: dict) -> dict:
    return {"type": 0, "pose": {"position": _xyz([0, 0, 0]), "orientation": _IDENTITY}, "thickness": 0.01,
            "scale_invariant": False, "points": [_xyz(p) for p in points], "color": color,
            "colors": [], "indices": []}


def _entity(t: dict, entity_id: str, **shapes) -> dict:
    entity = {"timestamp": t, "frame_id": "world", "id": entity_id, "lifetime": {"sec": 0, "nsec": 0},
              "frame_locked": False, "metadata": []}
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"):
        entity[kind] = shapes.get(kind, [])
    return entity
