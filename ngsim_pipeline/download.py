"""`ngsim download`: NGSIM from the US DOT open-data portal (Socrata dataset 8ect-6jqj).

Two ways, both resumable and verified, both recorded in ``download.json`` beside the data:

* rows: the combined CSV of one location through the SODA API, page by page in a stable
  order (``$order=:id``); a checkpoint after every page lets a rerun continue where an
  interrupted one stopped, and the rows written must equal the API's count;
* zips: the per-site zip attachments of the dataset, resumed with HTTP ranges.

Only the standard library speaks HTTP. Locations are checked against the known names
before they go into the API's query, so no user text reaches it. (A little over 300 lines:
both ways share the requests, retries, resume and record, and read best together.)
"""

from __future__ import annotations

import csv
import http.client
import io
import json
import os
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from ngsim_pipeline.atomic import file_sha256, fsync_handle, write_json_atomic
from ngsim_pipeline.errors import Interrupted, NgsimError, is_no_space, output_space
from ngsim_pipeline.guards import check_writable_folder
from ngsim_pipeline.progress import ProgressCallback
from ngsim_pipeline.sources.segments import LOCATIONS

DATASET_ID = "8ect-6jqj"
PORTAL_URL = "https://data.transportation.gov"
RECORD_NAME = "download.json"
# The export's 25 columns in its own order (docs/data.md §1c), as the API's field names.
FIELDS = (
    "vehicle_id", "frame_id", "total_frames", "global_time", "local_x", "local_y",
    "global_x", "global_y", "v_length", "v_width", "v_class", "v_vel", "v_acc", "lane_id",
    "o_zone", "d_zone", "int_id", "section_id", "direction", "movement", "preceding",
    "following", "space_headway", "time_headway", "location",
)  # fmt: skip
# Zip attachments are matched by these words in their file names (US-101-LosAngeles-CA.zip).
_ZIP_WORDS = {"us-101": "us-101", "i-80": "i-80", "lankershim": "lankershim", "peachtree": "peach"}

T = TypeVar("T")


@dataclass(frozen=True)
class DownloadOptions:
    """Where to fetch from and how: the portal (or a mirror), page size, retries, timeout."""

    base_url: str = PORTAL_URL
    page_size: int = 50_000
    retries: int = 3  # per page or range request, before the download stops (resumable)
    timeout_s: float = 60.0
    retry_wait_s: float = 2.0


@dataclass(frozen=True)
class Downloaded:
    """One file that is complete and verified."""

    name: str
    rows: int | None  # the rows written (combined CSV), None for a zip
    size: int
    sha256: str
    resumed: bool
    already_there: bool = False  # complete from an earlier run (same sha256): not fetched


def _check_location(location: str) -> str:
    name = location.strip().lower()
    if name not in LOCATIONS:
        raise NgsimError(f"unknown location {location!r}; known: {', '.join(LOCATIONS)}")
    return name


def resource_url(options: DownloadOptions, query: dict[str, str]) -> str:
    """The SODA resource URL of the dataset with a query (values URL-encoded)."""
    base = options.base_url.rstrip("/")
    return f"{base}/resource/{DATASET_ID}.csv?{urllib.parse.urlencode(query)}"


def _get(url: str, options: DownloadOptions, headers: dict[str, str] | None = None) -> Any:
    headers = {"User-Agent": "ngsim-pipeline", **(headers or {})}
    request = urllib.request.Request(url, headers=headers)
    try:
        return urllib.request.urlopen(request, timeout=options.timeout_s)
    except urllib.error.HTTPError as exc:
        if exc.code >= 500 or exc.code == 429:  # the server's trouble: worth another try
            raise ConnectionError(f"{url}: HTTP {exc.code} {exc.reason}") from None
        raise NgsimError(f"{url}: HTTP {exc.code} {exc.reason}") from None
    except (urllib.error.URLError, OSError) as exc:
        raise ConnectionError(f"{url}: {getattr(exc, 'reason', exc)}") from None


def _with_retries(what: str, options: DownloadOptions, fetch: Callable[[], T]) -> T:
    """Run one request, again after a dropped connection, up to `options.retries` times."""
    for attempt in range(options.retries + 1):
        try:
            return fetch()
        except (OSError, EOFError, http.client.HTTPException) as exc:
            if is_no_space(exc):  # our disk, not the connection: retrying cannot help
                raise
            last = exc
            if attempt < options.retries:
                time.sleep(options.retry_wait_s * (attempt + 1))
    raise NgsimError(
        f"{what}: the connection failed {options.retries + 1} time(s) ({last});"
        " run the same command again to resume"
    )


def _read_all(url: str, options: DownloadOptions) -> bytes:
    with _get(url, options) as response:
        return response.read()


def _parse_page(url: str, body: bytes) -> tuple[list[str], bytes, int]:
    """(header, the data lines as bytes, their row count) of one CSV page."""
    text = body.decode("utf-8-sig")
    header_line, _, data = text.partition("\n")
    header = next(csv.reader([header_line]))
    rows = sum(1 for row in csv.reader(io.StringIO(data)) if row)
    if rows and not data.endswith("\n"):
        raise ConnectionError(f"{url}: page ends inside a row")
    return header, data.encode("utf-8"), rows


def api_row_count(location: str, options: DownloadOptions) -> int:
    """The rows the API holds for one location."""
    query = {"$select": "count(*) as n", "$where": f"location='{_check_location(location)}'"}
    url = resource_url(options, query)
    body = _with_retries(url, options, lambda: _read_all(url, options))
    header, data, _ = _parse_page(url, body)
    values = next(csv.reader(io.StringIO(data.decode("utf-8"))), [])
    if header != ["n"] or len(values) != 1 or not values[0].isdigit():
        raise NgsimError(f"{url}: expected one count, got {body[:80]!r}")
    return int(values[0])


@contextmanager
def _appending(path: Path, size: int) -> Iterator[io.BufferedWriter]:
    """Open `path` for appending after its first `size` bytes (what a checkpoint vouches for)."""
    mode = "r+b" if path.exists() else "w+b"
    with path.open(mode) as handle:
        handle.truncate(size)
        handle.seek(size)
        yield handle


def download_rows(
    out_dir: Path,
    location: str,
    options: DownloadOptions,
    on_progress: ProgressCallback | None = None,
) -> Downloaded:
    """One location's rows as a combined CSV `ngsim-LOCATION.csv`, page by page, resumable."""
    location = _check_location(location)
    name = f"ngsim-{location}.csv"
    final, partial = out_dir / name, out_dir / f"{name}.part"
    checkpoint = out_dir / f".{name}.checkpoint.json"
    expected = api_row_count(location, options)
    base = {"location": location, "page_size": options.page_size, "api_rows": expected}
    state = {**base, "rows": 0, "bytes": 0}
    resumed = False
    if checkpoint.exists() and partial.exists():
        saved = json.loads(checkpoint.read_text(encoding="utf-8"))
        if {k: saved.get(k) for k in base} == base:
            state, resumed = saved, saved["rows"] > 0
    query = {
        "$select": ", ".join(FIELDS),
        "$where": f"location='{location}'",
        "$order": ":id",
        "$limit": str(options.page_size),
    }
    with _appending(partial, state["bytes"]) as handle:
        while True:
            url = resource_url(options, query | {"$offset": str(state["rows"])})
            body = _with_retries(url, options, lambda url=url: _read_all(url, options))
            header, data, rows = _parse_page(url, body)
            if header != list(FIELDS):
                raise NgsimError(f"{url}: header {','.join(header)} is not the 25 NGSIM fields")
            if rows > options.page_size:
                raise NgsimError(f"{url}: {rows:,} rows in a page of {options.page_size:,}")
            if state["bytes"] == 0:
                handle.write((",".join(FIELDS) + "\n").encode("utf-8"))
            handle.write(data)
            fsync_handle(handle)
            state = state | {"rows": state["rows"] + rows, "bytes": handle.tell()}
            write_json_atomic(checkpoint, state)
            if on_progress is not None:
                on_progress(name, state["rows"], expected)
            # a short page ends nothing by itself: the next offset asks for the rest
            if rows == 0 or state["rows"] >= expected:
                break
    if state["rows"] != expected:
        raise NgsimError(
            f"{name}: the API counts {expected:,} rows of {location} but its pages held"
            f" {state['rows']:,}; delete {partial.name} and {checkpoint.name} to start over"
        )
    os.replace(partial, final)
    checkpoint.unlink()
    size = final.stat().st_size
    return Downloaded(name, state["rows"], size, file_sha256(final), resumed)


def zip_attachments(options: DownloadOptions) -> list[dict[str, str]]:
    """The dataset's attachments (file name and asset id) from its metadata."""
    url = f"{options.base_url.rstrip('/')}/api/views/{DATASET_ID}.json"
    body = _with_retries(url, options, lambda: _read_all(url, options))
    try:
        attachments = json.loads(body)["metadata"]["attachments"]
        return [{"filename": a["filename"], "asset_id": a["assetId"]} for a in attachments]
    except (ValueError, KeyError, TypeError) as exc:
        raise NgsimError(f"{url}: no attachment list in the dataset's metadata ({exc})") from None


def _fetch_range(
    url: str, path: Path, options: DownloadOptions, on_progress: ProgressCallback | None
) -> int:
    """Append the bytes of `url` after those already in `path`; the full size."""
    have = path.stat().st_size if path.exists() else 0
    headers = {"Range": f"bytes={have}-"} if have else {}
    with _get(url, options, headers) as response:
        if have and response.status != 206:
            have = 0  # the server ignores ranges: start over
        length = response.headers.get("Content-Length")
        total = have + int(length) if length is not None else None
        with _appending(path, have) as handle:
            while block := response.read(1 << 20):
                handle.write(block)
                if on_progress is not None:
                    on_progress(path.name.removesuffix(".part"), handle.tell(), total)
            fsync_handle(handle)
            size = handle.tell()
    if total is not None and size != total:
        raise ConnectionError(f"{url}: {size:,} of {total:,} bytes")
    return size


def download_zip(
    out_dir: Path,
    location: str,
    options: DownloadOptions,
    on_progress: ProgressCallback | None = None,
) -> Downloaded:
    """The per-site zip of one location, resumed with HTTP ranges."""
    location = _check_location(location)
    word = _ZIP_WORDS[location]
    matches = [a for a in zip_attachments(options) if word in a["filename"].lower()]
    zips = [a for a in matches if a["filename"].lower().endswith(".zip")]
    if len(zips) != 1:
        found = ", ".join(a["filename"] for a in matches) or "none"
        raise NgsimError(f"no single zip attachment for {location} (found: {found})")
    name = Path(zips[0]["filename"]).name  # never a path from the server
    query = urllib.parse.urlencode({"download": "true", "filename": name})
    asset = urllib.parse.quote(zips[0]["asset_id"], safe="")
    url = f"{options.base_url.rstrip('/')}/api/views/{DATASET_ID}/files/{asset}?{query}"
    partial = out_dir / f"{name}.part"
    resumed = partial.exists() and partial.stat().st_size > 0
    _with_retries(url, options, lambda: _fetch_range(url, partial, options, on_progress))
    final = out_dir / name
    os.replace(partial, final)
    return Downloaded(name, None, final.stat().st_size, file_sha256(final), resumed)


def _already_complete(
    out_dir: Path, record: dict[str, Any], location: str, kind: str
) -> Downloaded | None:
    """A file that download.json lists for this location and kind, still with its sha256."""
    for name, entry in record["files"].items():
        path = out_dir / name
        if entry["location"] != location or entry["kind"] != kind or not path.is_file():
            continue
        if path.stat().st_size == entry["size"] and file_sha256(path) == entry["sha256"]:
            return Downloaded(name, entry["rows"], entry["size"], entry["sha256"], False, True)
    return None


def download(
    out_dir: str | Path,
    locations: Sequence[str] = ("us-101",),
    *,
    zips: bool = False,
    options: DownloadOptions = DownloadOptions(),
    on_progress: ProgressCallback | None = None,
) -> list[Downloaded]:
    """Fetch each location (rows or zip) into `out_dir` and record it in download.json.

    ``on_progress`` hears one step per file (its name): rows written of the API's count for
    a combined CSV, bytes of the Content-Length for a zip.
    """
    out_dir = Path(out_dir)
    if options.page_size < 1:
        raise NgsimError(f"--page-size must be at least 1, got {options.page_size}")
    check_writable_folder(out_dir, "--out")  # its files are written beside, then renamed
    out_dir.mkdir(parents=True, exist_ok=True)
    record_path = out_dir / RECORD_NAME
    record = {"dataset": DATASET_ID, "files": {}}
    if record_path.exists():
        record = json.loads(record_path.read_text(encoding="utf-8"))
    done = []
    for location in dict.fromkeys(_check_location(loc) for loc in locations):
        kind = "zip" if zips else "rows"
        complete = _already_complete(out_dir, record, location, kind)
        if complete is not None:
            done.append(complete)
            continue
        fetch = download_zip if zips else download_rows
        resume = f"the same command resumes the download into {out_dir}"
        try:
            with output_space(out_dir, tail=f"free some space and {resume}"):
                item = fetch(out_dir, location, options, on_progress)
        except KeyboardInterrupt:
            raise Interrupted(f"interrupted; {resume}") from None
        record["files"][item.name] = {
            "location": location,
            "source": options.base_url.rstrip("/"),
            "kind": "zip" if zips else "rows",
            "rows": item.rows,
            "api_rows": item.rows,  # equal, or the download stopped with an error
            "page_size": None if zips else options.page_size,
            "order": None if zips else ":id",
            "size": item.size,
            "sha256": item.sha256,
        }
        write_json_atomic(record_path, record)
        done.append(item)
    return done
