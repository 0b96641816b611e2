"""Reading Foxglove channels back as a user's tool would: JSON validated against its JSON
Schema (``jsonschema``), protobuf decoded from the schema's own descriptors (``protobuf``).
Used by test_recording.py (run.mcap) and test_live_view.py (the WebSocket server)."""

from __future__ import annotations

import functools
import json

import jsonschema
from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory


@functools.cache
def protobuf_class(schema_name: str, descriptor_set: bytes) -> type:
    """The message class ``schema_name`` of a serialized ``FileDescriptorSet``."""
    files = descriptor_pb2.FileDescriptorSet.FromString(descriptor_set)
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


@functools.cache
def json_validator(schema_data: bytes) -> jsonschema.protocols.Validator:
    """A validator of the JSON Schema ``schema_data``, itself checked against its metaschema."""
    schema = json.loads(schema_data)
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema, format_checker=cls.FORMAT_CHECKER)


def decode(schema_name: str, schema_encoding: str, schema_data: bytes, message_encoding: str, data: bytes) -> dict:
    """One message as a dict, checked against its schema (raises if it does not conform)."""
    if message_encoding == "json":
        assert schema_encoding == "jsonschema", schema_name
        value = json.loads(data)
        json_validator(bytes(schema_data)).validate(value)
        return value
    assert (message_encoding, schema_encoding) == ("protobuf", "protobuf"), schema_name
    message = protobuf_class(schema_name, bytes(schema_data)).FromString(bytes(data))
    assert message.SerializeToString(deterministic=True) or not data, schema_name
    return json_format.MessageToDict(message, preserving_proto_field_name=True)


def stamp_ns(value: dict) -> int:
    """A decoded ``google.protobuf.Timestamp`` (RFC 3339 text in the dict form) in ns."""
    from google.protobuf import timestamp_pb2

    stamp = timestamp_pb2.Timestamp()
    stamp.FromJsonString(value)
    return stamp.ToNanoseconds()
