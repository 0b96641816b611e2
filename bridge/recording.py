"""``--record mcap`` and ``--view``: every message of a run into ``<run>/run.mcap`` and to Foxglove.

One participant process taps the run (the first non-external one by name, chosen by the
launcher; every participant is handed every message of the step before, so any one sees
them all) after its done is sent, as its deferred file output: the tap never changes what
is computed or sent, and the run's other files keep their bytes. :class:`RunTap` converts
each step's messages once (:class:`bridge.foxglove_channels.FoxgloveView`: the channels,
their schemas, their stamps) and hands them to the recorder (:class:`McapRecorder`), the
live view (:class:`bridge.live_view.LiveView`) or both.

``log_time`` and ``publish_time`` of every MCAP message are sim time on the epoch of the
vehicles' ``.tlog`` (:func:`run_epoch_us`: 2024-01-01T00:00:00Z + sim time by default),
never wall time, so the same seed gives the same file and its messages line up with the
``.tlog`` in a tool that shows both.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from bridge.schemas.clock import DEFAULT_EPOCH_US, Message

if TYPE_CHECKING:  # the channels (foxglove, pymavlink's dialect) load with the first tap, not with the CLI
    from bridge.foxglove_channels import ViewMessage

RECORD_FILE = "run.mcap"
RECORD_FORMATS = ("mcap",)
DEFAULT_VIEW_PORT = 8765  # --view's port, as Foxglove's own examples
VIEW_HOST = "127.0.0.1"  # the live view listens on loopback only


def run_epoch_us(participants_params: list[dict]) -> int:
    """Unix time of sim time 0 in the vehicles' ``.tlog``, µs: the first ``mavlink.epoch_us``
    a participant's parameters set (``--tlog-epoch wall`` sets it on every vehicle), or the
    default epoch."""
    for params in participants_params:
        mavlink = params.get("mavlink")
        if isinstance(mavlink, dict) and mavlink.get("epoch_us") is not None:
            return int(mavlink["epoch_us"])
    return DEFAULT_EPOCH_US


class McapRecorder:
    """Write channel messages into the MCAP file ``path``, stamped on ``epoch_us``."""

    def __init__(self, path: Path, epoch_us: int) -> None:
        from mcap.writer import CompressionType, Writer  # here: runs without --record never import it

        self.epoch_us = epoch_us
        self._file = open(path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="skyground")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence = 0

    def _channel_id(self, message: ViewMessage) -> int:
        channel = message.channel
        channel_id = self._channels.get(channel.topic)
        if channel_id is None:
            schema_id = self._schemas.get(channel.schema_name)
            if schema_id is None:
                schema_id = self._schemas[channel.schema_name] = self._writer.register_schema(
                    name=channel.schema_name, encoding=channel.schema_encoding, data=channel.schema_data)
            channel_id = self._channels[channel.topic] = self._writer.register_channel(
                topic=channel.topic, message_encoding=channel.message_encoding, schema_id=schema_id)
        return channel_id

    def write(self, messages: list[ViewMessage]) -> None:
        """Add ``messages`` to the file."""
        from bridge.foxglove_channels import epoch_ns

        for message in messages:
            t_ns = epoch_ns(self.epoch_us, message.t_us)
            self._writer.add_message(self._channel_id(message), log_time=t_ns, publish_time=t_ns,
                                     data=message.data, sequence=self._sequence)
            self._sequence += 1

    def close(self) -> None:
        if not self._file.closed:
            self._writer.finish()
            self._file.close()


class RunTap:
    """Every message of a run into ``run.mcap`` and/or a live Foxglove view (module docstring).

    Parameters
    ----------
    out_dir : Path
        The run folder (``record``: ``run.mcap`` is written there).
    record : str
        ``"mcap"`` or ``""``.
    view_port : int
        TCP port of the Foxglove WebSocket server (``--view``), 0: no live view.
    epoch_us : int
        Unix time of sim time 0, µs (:func:`run_epoch_us`).
    """

    def __init__(self, out_dir: Path, record: str, view_port: int, epoch_us: int) -> None:
        from bridge.foxglove_channels import FoxgloveView

        self.view = FoxgloveView(epoch_us)
        self.recorder = McapRecorder(Path(out_dir) / RECORD_FILE, epoch_us) if record else None
        self.live = None
        if view_port:
            from bridge.live_view import LiveView  # here: runs without --view never start a server

            try:
                self.live = LiveView(view_port, epoch_us, VIEW_HOST)
            except BaseException:
                self.close()
                raise

    def record(self, t_us: int, messages: list[Message]) -> None:
        """Tap ``messages``, received by the step at simulated time ``t_us``."""
        converted = self.view.messages(t_us, messages)
        if self.recorder is not None:
            self.recorder.write(converted)
        if self.live is not None:
            self.live.show(t_us, converted)

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.close()
        if self.live is not None:
            self.live.close()
