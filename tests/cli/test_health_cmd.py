"""``rover health``: both ports must answer (the docker healthcheck)."""

from __future__ import annotations

import http.server
import socket
import threading

from server.cli.health_cmd import check


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_check_needs_every_url_to_answer() -> None:
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        up = f"http://127.0.0.1:{server.server_address[1]}/"
        assert check({"api": up}, 3.0) == []
        down = f"http://127.0.0.1:{_closed_port()}/"
        problems = check({"api": up, "console": down}, 3.0)
        assert len(problems) == 1 and problems[0].startswith("console (")
    finally:
        server.shutdown()
        server.server_close()
