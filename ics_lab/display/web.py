"""rerun's web viewer served from this machine on 127.0.0.1, for a browser here or on a laptop
(through an ssh tunnel), with nothing fetched from the internet.

rerun serves its web viewer (a page, and the viewer's JavaScript and WebAssembly, all from
the rerun-sdk wheel); its page links a web font on fonts.googleapis.com, and the viewer
fetches the examples of its welcome screen from app.rerun.io. ``PageServer`` stands in
front of rerun's web server: it passes every file through but the page, from which it drops
the font's links (the page's loading text falls back to the browser's sans-serif; the viewer
draws its own fonts), and answers the examples list with an empty one; it also serves the
files it is given (a recording, which the viewer downloads and draws in the browser). The
page's URL (``page_url``) hides the welcome screen and points the viewer at that list and
at the recording: a file it serves, or a live stream's server.
"""

from __future__ import annotations

import http.client
import http.server
import re
import shutil
import threading
from pathlib import Path
from urllib.parse import quote

LOCAL = "127.0.0.1"
EXAMPLES = "/ics-lab-no-examples.json"  # the welcome screen's examples: none
_FONT_LINKS = re.compile(rb'\s*<link[^>]*(?:fonts\.googleapis\.com|fonts\.gstatic\.com)[^>]*/>', re.S)
_HOP_BY_HOP = {"connection", "keep-alive", "transfer-encoding", "te", "trailer", "upgrade", "proxy-authenticate",
               "proxy-authorization"}


def page_url(port: int, data_url: str) -> str:
    """The web viewer's page on ``port`` of 127.0.0.1, showing the data served at ``data_url``."""
    return (f"http://{LOCAL}:{port}/?url={quote(data_url, safe='')}&hide_welcome_screen"
            f"&manifest_url={quote(f'http://{LOCAL}:{port}{EXAMPLES}', safe='')}")


def offline_page(html: bytes) -> bytes:
    """rerun's page without its links to a font on the internet."""
    return _FONT_LINKS.sub(b"", html)


class PageServer:
    """Serves rerun's web viewer, found at ``upstream`` (a port of 127.0.0.1), on ``port`` of
    127.0.0.1 (see the module docstring), in a thread, until ``close()``."""

    def __init__(self, port: int, upstream: int, files: dict[str, Path] | None = None) -> None:
        self.upstream = upstream
        handler = type("Handler", (_Handler,), {"upstream": upstream, "files": dict(files or {})})
        self.server = http.server.ThreadingHTTPServer((LOCAL, port), handler)
        self.server.daemon_threads = True
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, name="ics-lab web viewer", daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(timeout=5)

    def __enter__(self) -> PageServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Handler(http.server.BaseHTTPRequestHandler):
    upstream: int
    files: dict[str, Path]
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: object) -> None:  # noqa: A002 - the base class's name
        pass  # a browser's every request is no news to the person who opened it

    def do_GET(self) -> None:  # noqa: N802 - http.server's name
        path = self.path.split("?", 1)[0]
        if path == EXAMPLES:
            return self._send(200, b"[]", {"Content-Type": "application/json"})
        if path in self.files:
            return self._send_file(self.files[path])
        try:
            connection = http.client.HTTPConnection(LOCAL, self.upstream, timeout=30)
            connection.request("GET", self.path, headers={"Accept-Encoding": "identity"})
            response = connection.getresponse()
        except OSError as exc:
            return self._send(502, f"rerun's web viewer does not answer ({exc})".encode(),
                              {"Content-Type": "text/plain"})
        try:
            headers = {name: value for name, value in response.getheaders() if name.lower() not in _HOP_BY_HOP}
            if path in ("/", "/index.html") and response.status == 200:
                body = offline_page(response.read())
                headers.pop("Content-Length", None)
                headers.pop("content-length", None)
                return self._send(response.status, body, headers)
            self.send_response(response.status)
            for name, value in headers.items():
                self.send_header(name, value)
            if not any(name.lower() == "content-length" for name in headers):
                self.send_header("Connection", "close")
                self.close_connection = True
            self.end_headers()
            while chunk := response.read(1 << 20):
                self.wfile.write(chunk)
        except (BrokenPipeError, ConnectionResetError):  # the browser went away
            self.close_connection = True
        finally:
            connection.close()

    def _send_file(self, path: Path) -> None:
        try:
            with open(path, "rb") as fh:
                size = path.stat().st_size
                self.send_response(200)
                self.send_header("Content-Type", "application/octet-stream")
                self.send_header("Content-Length", str(size))
                self.end_headers()
                shutil.copyfileobj(fh, self.wfile, 1 << 20)
        except (BrokenPipeError, ConnectionResetError):
            self.close_connection = True
        except OSError as exc:
            self._send(404, f"{path.name}: cannot read it ({exc.strerror})".encode(), {"Content-Type": "text/plain"})

    def _send(self, status: int, body: bytes, headers: dict[str, str]) -> None:
        self.send_response(status)
        for name, value in headers.items():
            if name.lower() != "content-length":
                self.send_header(name, value)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)
