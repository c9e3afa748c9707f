"""A Meshcat server bound to one host (loopback by default), run as a child process.

meshcat 0.3.2's ``meshcat-server`` binds its ZeroMQ socket to ``127.0.0.1`` but lets
Tornado listen on every interface (``app.listen(port)`` without an address). This module
runs the same bridge with the web server bound to ``--host`` as well. It is executed as a
script (``python _server.py``) so that the child does not import visway; it prints
``zmq_url=...`` and ``web_url=...`` on stdout, then serves until terminated.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Sequence
from typing import Any


def _bridge_class() -> Any:
    from meshcat.servers import zmqserver

    class LoopbackBridge(zmqserver.ZMQWebSocketBridge):  # type: ignore[misc]
        """The Meshcat bridge with Tornado bound to ``self.host`` only."""

        def make_app(self) -> Any:
            app = super().make_app()
            listen = app.listen
            host = self.host

            def listen_on_host(port: int, **kwargs: Any) -> Any:
                kwargs["address"] = host
                return listen(port, **kwargs)

            app.listen = listen_on_host
            return app

    return LoopbackBridge


def main(argv: Sequence[str] | None = None) -> int:
    """Serve Meshcat on ``--host``: web port from ``--port`` up, ZeroMQ from ``--zmq-port`` up."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=7000)
    parser.add_argument("--zmq-port", type=int, default=6000)
    parser.add_argument(
        "--parent-pid", type=int, default=None, help="exit when this process is gone"
    )
    args = parser.parse_args(argv)

    from meshcat.servers import zmqserver

    # find_available_port reads these module globals at call time: start the search at the
    # requested ports and take the next free one.
    zmqserver.DEFAULT_FILESERVER_PORT = args.port
    zmqserver.DEFAULT_ZMQ_PORT = args.zmq_port
    bridge = _bridge_class()(host=args.host)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    print(f"pid={os.getpid()}", flush=True)
    # Nobody reads our stdout any more: do not let a full pipe block the server.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    if args.parent_pid is not None:
        _exit_with_parent(bridge, args.parent_pid)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()
    return 0


def _exit_with_parent(bridge: Any, parent_pid: int) -> None:
    """Stop serving when the parent dies (killed, crashed kernel): no orphaned server."""
    import tornado.ioloop

    def check() -> None:
        if os.getppid() != parent_pid:
            bridge.ioloop.stop()

    tornado.ioloop.PeriodicCallback(check, 500).start()


if __name__ == "__main__":
    sys.exit(main())
