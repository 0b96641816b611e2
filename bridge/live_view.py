"""``--view``: the run served live over the Foxglove WebSocket protocol (``foxglove-sdk``).

:class:`LiveView` starts the SDK's WebSocket server (subprotocol ``foxglove.sdk.v1``, the
successor of ``foxglove.websocket.v1`` with the same operations) on the loopback interface
(``skyground run --view``) and logs every channel message of :mod:`bridge.foxglove_channels`
to it as the run goes, the same channels ``run.mcap`` holds. It advertises the ``time``
capability and broadcasts each step's sim time (on the ``.tlog`` epoch), so Foxglove's
clock is the simulation's. The server has its own SDK context: nothing else logged in the
process (another run in a sweep, a user's own Foxglove channels) reaches it.

Foxglove: *Open connection* -> *Foxglove WebSocket* -> ``ws://localhost:8765``.
"""

from __future__ import annotations

import foxglove

from bridge.foxglove_channels import Channel, ViewMessage, epoch_ns


class ViewUnavailable(RuntimeError):
    """The live view's server could not start."""


class LiveView:
    """A Foxglove WebSocket server showing a run (see the module docstring).

    Parameters
    ----------
    port : int
        TCP port.
    epoch_us : int
        Unix time of sim time 0, µs.
    host : str
        Address to listen on (``skyground run --view``: 127.0.0.1, :data:`bridge.recording.VIEW_HOST`).
    name : str
        Server name shown in Foxglove.

    Raises
    ------
    ViewUnavailable
        The server could not start (the port is taken).
    """

    def __init__(self, port: int, epoch_us: int, host: str, name: str = "skyground") -> None:
        self.epoch_us = epoch_us
        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(name=name, host=host, port=port,
                                                 capabilities=[foxglove.Capability.Time], context=self._context)
        except RuntimeError as exc:  # foxglove's FoxgloveError
            raise ViewUnavailable(f"live view: cannot listen on {host}:{port}: {exc}") from None
        self._channels: dict[str, foxglove.Channel] = {}

    @property
    def port(self) -> int:
        return self._server.port

    def _channel(self, channel: Channel) -> foxglove.Channel:
        live = self._channels.get(channel.topic)
        if live is None:
            schema = foxglove.Schema(name=channel.schema_name, encoding=channel.schema_encoding,
                                     data=channel.schema_data)
            live = self._channels[channel.topic] = foxglove.Channel(
                channel.topic, schema=schema, message_encoding=channel.message_encoding, context=self._context)
        return live

    def show(self, t_us: int, messages: list[ViewMessage]) -> None:
        """Log ``messages`` and set the clients' time to sim time ``t_us``."""
        for message in messages:
            self._channel(message.channel).log(message.data, log_time=epoch_ns(self.epoch_us, message.t_us))
        self._server.broadcast_time(epoch_ns(self.epoch_us, t_us))

    def close(self) -> None:
        self._server.stop()
