"""A static file server on 127.0.0.1 for the viewer test: the host page, React 17's UMD
builds and Studio's bundle, each under its own URL prefix. Stops with ``close()``."""

from __future__ import annotations

import functools
import threading
from http import HTTPStatus
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import unquote, urlsplit


class _Handler(SimpleHTTPRequestHandler):
    extensions_map = {**SimpleHTTPRequestHandler.extensions_map, ".wasm": "application/wasm", ".js": "text/javascript"}

    def __init__(self, *args: object, routes: dict[str, Path], **kwargs: object) -> None:
        self.routes = routes
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def translate_path(self, path: str) -> str:
        url = unquote(urlsplit(path).path)
        for prefix, folder in sorted(self.routes.items(), key=lambda kv: -len(kv[0])):
            if url == prefix.rstrip("/") or url.startswith(prefix):
                rest = url[len(prefix):].lstrip("/") or "index.html"
                target = (folder / rest).resolve()
                if folder.resolve() in target.parents or target == folder.resolve():
                    return str(target)
        return str(Path("/nonexistent"))

    def send_head(self):  # type: ignore[no-untyped-def]
        if urlsplit(self.path).path == "/":
            self.path = "/index.html" + (("?" + urlsplit(self.path).query) if urlsplit(self.path).query else "")
        return super().send_head()

    def end_headers(self) -> None:
        self.send_header("Cache-Control", "no-store")
        super().end_headers()

    def log_message(self, format: str, *args: object) -> None:  # quiet
        return

    def do_POST(self) -> None:
        self.send_error(HTTPStatus.METHOD_NOT_ALLOWED)


class StaticServer:
    """Serve ``routes`` (URL prefix -> folder) on 127.0.0.1 on a free port."""

    def __init__(self, routes: dict[str, Path]) -> None:
        handler = functools.partial(_Handler, routes=routes)
        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), handler)
        self.httpd.daemon_threads = True
        self.port = int(self.httpd.server_address[1])
        self.url = f"http://127.0.0.1:{self.port}"
        self._thread = threading.Thread(target=self.httpd.serve_forever, name="viewer-static", daemon=True)
        self._thread.start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self._thread.join(timeout=10)
