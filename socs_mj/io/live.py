"""The live view: a run's log topics served over the Foxglove WebSocket protocol as it
runs (`socs run --live`), for the Foxglove app's "Open connection" at ws://host:port.

The LogWriter mirrors every channel it registers and every message it writes here,
so a live client sees the same topics, schemas and messages as run.mcap. A client
that subscribes to /scene/static after the run began is sent it again: that scene
(arena, obstacles, depot, goal) is written once, at the start.
"""

from __future__ import annotations

import time

import foxglove

LINGER_S = 0.5
"""How long the server stays up after the run, so viewers get its last messages: stopping
drops what is still queued for them."""
LATCHED = ("/scene/static",)
"""Topics written once, whose last message every new subscriber gets."""


class LiveView:
    """A Foxglove WebSocket server on its own context, fed by a LogWriter (`mirror`)."""

    def __init__(self, port: int = 8765, host: str = "127.0.0.1"):
        self.context = foxglove.Context()
        self.channels: dict[str, foxglove.Channel] = {}
        self.latest: dict[str, tuple[int, bytes]] = {}
        self.server = foxglove.start_server(
            name="socs_mj",
            host=host,
            port=port,
            context=self.context,
            server_listener=_Latch(self),
        )

    @property
    def port(self) -> int:
        return self.server.port

    def add_channel(self, topic: str, encoding: str, schema: str, schema_encoding: str, data):
        """One channel, with its schema as the log registers it."""
        self.channels[topic] = foxglove.Channel(
            topic,
            message_encoding=encoding,
            schema=foxglove.Schema(name=schema, encoding=schema_encoding, data=data),
            context=self.context,
        )

    def log(self, topic: str, ns: int, data: bytes) -> None:
        if topic in LATCHED:
            self.latest[topic] = (ns, data)
        self.channels[topic].log(data, log_time=ns)

    def close(self) -> None:
        time.sleep(LINGER_S)
        self.server.stop()


class _Latch(foxglove.ServerListener):
    """Sends a latched topic's message to a client that subscribes late."""

    def __init__(self, view: LiveView):
        self.view = view

    def on_subscribe(self, client, channel) -> None:
        latest = self.view.latest.get(channel.topic)
        if latest is not None:
            ns, data = latest
            self.view.channels[channel.topic].log(data, log_time=ns)
