"""A minimal Foxglove WebSocket client for the tests: what the app does on connect (read the
advertised channels, subscribe) and the decoding of what it receives (protobuf schemas from the
advertisement, JSON rows)."""

from __future__ import annotations

import base64
import json
import struct
import time
from collections.abc import Callable

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01  # binary opcode: subscription id (u32), log time (u64), payload


def protobuf_decoder(schema_name: str, descriptor_set: bytes) -> Callable:
    """``FromString`` of message ``schema_name`` described by a serialized FileDescriptorSet
    (what a protobuf channel advertises, base64-decoded)."""
    files = descriptor_pb2.FileDescriptorSet.FromString(descriptor_set)
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name)).FromString


class FoxgloveClient:
    def __init__(self, url: str, timeout: float = 10.0):
        # max_size None: the robot's scene is one message of about 20 MB
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=timeout).__enter__()
        self.channels: dict[str, dict] = {}  # topic -> advertised channel
        self.messages: dict[str, list] = {}  # topic -> decoded messages, in arrival order
        self.log_times: dict[str, list[int]] = {}
        self._decoders: dict[int, tuple[str, Callable]] = {}
        self._next_sub = 1

    def close(self) -> None:
        self.ws.close()

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _decoder(self, ch: dict) -> Callable:
        if ch["encoding"] == "json":
            return lambda data: json.loads(data)
        assert ch["encoding"] == "protobuf" and ch["schemaEncoding"] == "protobuf", ch
        return protobuf_decoder(ch["schemaName"], base64.b64decode(ch["schema"]))

    def pump(self, timeout: float) -> None:
        """Handle what arrives within ``timeout`` s (at least one frame if one is there)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                frame = self.ws.recv(timeout=max(0.0, deadline - time.monotonic()))
            except TimeoutError:
                return
            if isinstance(frame, bytes):
                if frame[0] == MESSAGE_DATA:
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    if sub in self._decoders:
                        topic, decode = self._decoders[sub]
                        self.messages.setdefault(topic, []).append(decode(frame[13:]))
                        self.log_times.setdefault(topic, []).append(log_time)
            else:
                msg = json.loads(frame)
                if msg.get("op") == "advertise":
                    for ch in msg["channels"]:
                        self.channels[ch["topic"]] = ch
                elif msg.get("op") == "unadvertise":
                    gone = set(msg["channelIds"])
                    self.channels = {t: c for t, c in self.channels.items() if c["id"] not in gone}
            if time.monotonic() >= deadline:
                return

    def wait(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() >= deadline:
                raise AssertionError(
                    f"timed out after {timeout} s waiting for {what}; channels "
                    f"{sorted(self.channels)}, received { ({t: len(m) for t, m in self.messages.items()}) }"
                )
            self.pump(0.05)

    def subscribe(self, topics) -> None:
        subs = []
        for topic in topics:
            ch = self.channels[topic]
            sub = self._next_sub
            self._next_sub += 1
            self._decoders[sub] = (topic, self._decoder(ch))
            subs.append({"id": sub, "channelId": ch["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
