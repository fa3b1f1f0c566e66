"""A local stand-in for the open-data portal's NGSIM API (127.0.0.1, bounded, stops by itself).

It speaks the forms `ngsim download` uses: the SODA resource CSV with `$select`, `$where`
(`location='...'`), `$order=:id`, `$limit`, `$offset` and `count(*)`; the dataset's
metadata with its attachments; attachment downloads with HTTP ranges. Rows come from the
project's generator in the combined format. `drop_request` names a request (1-based,
counting page and file requests) whose connection is closed halfway through its body.
"""

from __future__ import annotations

import csv
import io
import json
import re
import threading
import urllib.parse
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

from ngsim_pipeline.download import DATASET_ID, FIELDS

LIFETIME_S = 120.0  # the server shuts itself down after this, whatever the test does


@dataclass
class PortalData:
    """What the fake portal serves: combined rows in portal order, and attachments."""

    rows: list[list[str]]  # the 25 columns, `location` last
    attachments: dict[str, bytes] = field(default_factory=dict)  # file name -> bytes
    drop_request: int | None = None
    requests: list[str] = field(default_factory=list)  # paths asked (and ranges), in order

    @classmethod
    def from_combined_csv(cls, path: Path) -> PortalData:
        """The rows of a combined CSV the generator wrote, in file order (the `:id` order)."""
        with path.open(newline="", encoding="utf-8-sig") as handle:
            reader = csv.reader(handle)
            next(reader)
            return cls(rows=[row for row in reader if row])


def _socrata_csv(header: list[str], rows: list[list[str]]) -> bytes:
    """CSV as the SODA API writes it: header and every non-empty value in quotes."""
    out = io.StringIO()
    out.write(",".join(f'"{name}"' for name in header) + "\n")
    for row in rows:
        out.write(",".join(f'"{v}"' if v != "" else "" for v in row) + "\n")
    return out.getvalue().encode("utf-8")


class _Handler(BaseHTTPRequestHandler):
    data: PortalData

    def log_message(self, format: str, *args: object) -> None:  # noqa: A002 - quiet tests
        pass

    def _send(self, body: bytes, status: int = 200, headers: dict[str, str] | None = None) -> None:
        ranged = self.headers.get("Range")
        self.data.requests.append(self.path + (f" [{ranged}]" if ranged else ""))
        drop = self.data.drop_request == len(self.data.requests)
        self.send_response(status)
        self.send_header("Content-Length", str(len(body)))
        for name, value in (headers or {}).items():
            self.send_header(name, value)
        self.end_headers()
        if drop:  # half the body, then the connection goes away
            self.wfile.write(body[: len(body) // 2])
            self.wfile.flush()
            self.close_connection = True
            self.connection.shutdown(2)
            return
        self.wfile.write(body)

    def do_GET(self) -> None:  # noqa: N802 - http.server's name
        url = urllib.parse.urlsplit(self.path)
        query = dict(urllib.parse.parse_qsl(url.query))
        if url.path == f"/resource/{DATASET_ID}.csv":
            self._resource(query)
        elif url.path == f"/api/views/{DATASET_ID}.json":
            names = sorted(self.data.attachments)
            meta = {"metadata": {"attachments": [{"filename": n, "assetId": n} for n in names]}}
            self._send(json.dumps(meta).encode())
        elif url.path.startswith(f"/api/views/{DATASET_ID}/files/"):
            self._file(urllib.parse.unquote(url.path.rsplit("/", 1)[1]))
        else:
            self._send(b"not found", status=404)

    def _resource(self, query: dict[str, str]) -> None:
        where = re.fullmatch(r"location='([a-z0-9-]+)'", query.get("$where", ""))
        if where is None:
            self._send(b"bad $where", status=400)
            return
        rows = [r for r in self.data.rows if r[-1] == where.group(1)]
        if query.get("$select") == "count(*) as n":
            self._send(_socrata_csv(["n"], [[str(len(rows))]]))
            return
        if [s.strip() for s in query.get("$select", "").split(",")] != list(FIELDS):
            self._send(b"bad $select", status=400)
            return
        if query.get("$order") != ":id":
            self._send(b"no stable order", status=400)
            return
        offset, limit = int(query.get("$offset", 0)), int(query.get("$limit", 1000))
        self._send(_socrata_csv(list(FIELDS), rows[offset : offset + limit]))

    def _file(self, name: str) -> None:
        body = self.data.attachments.get(name)
        if body is None:
            self._send(b"no such file", status=404)
            return
        ranged = re.fullmatch(r"bytes=(\d+)-", self.headers.get("Range", ""))
        if ranged:
            start = int(ranged.group(1))
            span = f"bytes {start}-{len(body) - 1}/{len(body)}"
            self._send(body[start:], status=206, headers={"Content-Range": span})
        else:
            self._send(body)


@contextmanager
def portal(data: PortalData) -> Iterator[str]:
    """Serve `data` on 127.0.0.1 (a free port) and yield the base URL; stop on exit."""
    handler = type("Handler", (_Handler,), {"data": data})
    server = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05})
    thread.daemon = True
    thread.start()
    timer = threading.Timer(LIFETIME_S, server.shutdown)
    timer.daemon = True
    timer.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        timer.cancel()
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)
