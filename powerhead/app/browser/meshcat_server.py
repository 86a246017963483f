"""A meshcat server that listens on 127.0.0.1 only, and its lifecycle.

meshcat 0.3.2's own server binds its web server to every interface; this one wraps the same
bridge so that both the web server and the ZeroMQ socket listen on loopback. The server runs
in its own process session (so a terminal's Ctrl-C reaches us first); :class:`LoopbackServer`
kills its whole process group on close, at interpreter exit, and on SIGTERM/SIGINT.

Run directly: ``python -m powerhead.app.browser.meshcat_server`` prints ``zmq_url=`` and ``web_url=``.
"""

from __future__ import annotations

import atexit
import os
import re
import signal
import subprocess
import sys
import time
from types import FrameType
from typing import Any

from powerhead.exceptions import InputError

HOST = "127.0.0.1"


def _die_with_parent() -> None:  # pragma: no cover - runs in the child process
    """Ask Linux to SIGKILL this process when its parent dies, whatever kills the parent
    (SIGKILL and SIGHUP included); exit now if the parent is already gone."""
    parent = int(os.environ.get("POWERHEAD_PARENT_PID", "0"))
    if sys.platform.startswith("linux"):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0)
    if parent and os.getppid() != parent:
        os._exit(0)


def _serve() -> None:  # pragma: no cover - runs in the child process
    _die_with_parent()
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self) -> Any:
            app = super().make_app()
            listen = app.listen

            def listen_loopback(port: int, **kwargs: Any) -> Any:
                return listen(port, address=HOST, **kwargs)

            app.listen = listen_loopback
            return app

    port = os.environ.get("POWERHEAD_MESHCAT_PORT")
    bridge = LoopbackBridge(host=HOST, port=int(port) if port else None)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


class LoopbackServer:
    """Start the loopback meshcat server as a subprocess; ``close()`` always stops it."""

    def __init__(self, timeout: float = 20.0, port: int | None = None) -> None:
        self._previous: dict[int, Any] = {}
        env = dict(os.environ)
        env["POWERHEAD_PARENT_PID"] = str(os.getpid())
        if port is not None:
            env["POWERHEAD_MESHCAT_PORT"] = str(port)
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "powerhead.app.browser.meshcat_server"],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )
        self.zmq_url = ""
        self.web_url = ""
        deadline = time.monotonic() + timeout
        assert self.proc.stdout is not None
        while not (self.zmq_url and self.web_url):
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self.close()
                where = f"127.0.0.1:{port}" if port is not None else "127.0.0.1"
                raise InputError(
                    "meshcat server",
                    where,
                    "did not start (is the port in use by another program?)",
                )
            line = self.proc.stdout.readline().decode("utf-8").strip()
            if m := re.match(r"zmq_url=(\S+)", line):
                self.zmq_url = m.group(1)
            elif m := re.match(r"web_url=(\S+)", line):
                self.web_url = m.group(1)
        atexit.register(self.close)
        for sig in (signal.SIGTERM, signal.SIGINT):
            try:
                self._previous[sig] = signal.signal(sig, self._on_signal)
            except ValueError:  # not in the main thread
                pass

    @property
    def pid(self) -> int:
        return self.proc.pid

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        self.close()
        previous = self._previous.get(signum)
        if callable(previous):
            previous(signum, frame)
        elif signum == signal.SIGINT:
            raise KeyboardInterrupt
        else:
            raise SystemExit(128 + signum)

    def close(self) -> None:
        """Kill the server's process group and reap it (idempotent)."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait(timeout=10)
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        for sig, previous in self._previous.items():
            try:
                signal.signal(sig, previous)
            except (ValueError, TypeError):
                pass
        self._previous = {}

    def __enter__(self) -> LoopbackServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


if __name__ == "__main__":  # pragma: no cover
    _serve()
