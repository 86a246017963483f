"""A meshcat scene kept in this process, and meshcat's self-contained page of it, without a server.

meshcat writes a static page from its server's scene tree: each command the visualizer sends
is stored in the tree by the server's own handler, and the page is the server's answer to
``get_scene``. :class:`StaticScene` is a visualizer window that runs that same handler
(meshcat's ``ZMQWebSocketBridge.handle_zmq``) here, on a tree of its own, with no socket, no
subprocess and no ZeroMQ context in use. The page is therefore the one the server would write
for the same commands (a test holds the two to the same bytes), and it can be written in any
process, a forked child included.

Commands are packed by msgpack's compiled packer into the bytes meshcat's own pure-Python
packer (``umsgpack``, which the visualizer uses) makes: the same encodings for every type a
command holds (maps, arrays, strings as str, bytes as bin, floats as float 64, meshcat's
numpy extensions), about 10x faster.
"""

from __future__ import annotations

from typing import Any

import msgpack
import numpy as np
import umsgpack
from meshcat.servers.tree import SceneTree
from meshcat.servers.zmqserver import ZMQWebSocketBridge

from powerhead.exceptions import InternalError


def _like_umsgpack(obj: Any) -> Any:
    """What umsgpack makes of the values msgpack does not pack itself."""
    if isinstance(obj, umsgpack.Ext):
        return msgpack.ExtType(obj.type, obj.data)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, tuple):
        return list(obj)
    raise InternalError("meshcat scene", type(obj).__name__, "is not a value meshcat packs")


def pack(data: Any) -> bytes:
    """``umsgpack.packb(data)``'s bytes, by the compiled packer."""
    return msgpack.packb(data, use_bin_type=True, default=_like_umsgpack, strict_types=False)


class _Reply:
    """The server's reply socket, as the handler uses it: what it sends is kept."""

    def __init__(self) -> None:
        self.sent = b""

    def send(self, data: bytes) -> None:
        self.sent = data


class StaticScene:
    """A meshcat window (``meshcat.Visualizer(window=StaticScene())``) that keeps the scene
    tree as meshcat's server does, and gives its page (:meth:`html`)."""

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.websocket_pool: list[Any] = []  # the handler forwards to these: none here
        self.zmq_socket = _Reply()

    def forward_to_websockets(self, frames: list[bytes]) -> None:
        """No browser is connected to a static scene."""

    def send(self, command: Any) -> None:
        """Store one visualizer command (``set_object``, ``set_transform``, ``set_property``,
        ``set_animation``, ``delete``) as the server would."""
        data = command.lower()
        frames = [data["type"].encode("utf-8"), data["path"].encode("utf-8"), pack(data)]
        self._handle(frames)
        if self.zmq_socket.sent != b"ok":
            raise InternalError("meshcat scene", data["type"], self.zmq_socket.sent.decode())

    def html(self) -> str:
        """meshcat's self-contained page of the scene (its viewer's script and the commands)."""
        self._handle([b"get_scene"])
        return self.zmq_socket.sent.decode("utf-8")

    def _handle(self, frames: list[bytes]) -> None:
        ZMQWebSocketBridge.handle_zmq(self, frames)
