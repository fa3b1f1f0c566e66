"""Segment names: from a per-segment file's name and folders, or from a combined CSV's data.

A segment is one 15-minute recording, named ``<location>/<name>`` (docs/selection.md §1, Segment).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from datetime import datetime, timedelta
from zoneinfo import ZoneInfo

from ngsim_pipeline.errors import NgsimError

LOCATIONS = ("us-101", "i-80", "lankershim", "peachtree")

# The six recordings NGSIM ships as per-segment files, by their normalised names.
KNOWN_SEGMENTS = {
    "0750am-0805am": "us-101",
    "0805am-0820am": "us-101",
    "0820am-0835am": "us-101",
    "0400pm-0415pm": "i-80",
    "0500pm-0515pm": "i-80",
    "0515pm-0530pm": "i-80",
}

# Local time of each site, for naming recordings of the combined CSV by clock time.
TIME_ZONES = {
    "us-101": "America/Los_Angeles",
    "i-80": "America/Los_Angeles",
    "lankershim": "America/Los_Angeles",
    "peachtree": "America/New_York",
}

# Below this, a recording start is no epoch time in ms (Peachtree carries 10-digit values).
EPOCH_MS_MIN = 10**12
_FIVE_MIN_MS = 5 * 60 * 1000
_SPAN = timedelta(minutes=15)

# Site names as they appear in file and folder names (US-101-LosAngeles-CA, i101_..., i80-...).
_SITE_PATTERNS = (
    (re.compile(r"(?<![a-z0-9])(?:us|i)[-_ ]?101(?![0-9])"), "us-101"),
    (re.compile(r"(?<![a-z0-9])i[-_ ]?80(?![0-9])"), "i-80"),
    (re.compile(r"lankershim"), "lankershim"),
    (re.compile(r"peachtree"), "peachtree"),
)
_TIME_RANGE = re.compile(r"(?<![0-9])([0-9]{4})(am|pm)?-([0-9]{4})(am|pm)?(?![0-9])")


def site_in(text: str) -> str | None:
    """The NGSIM site that a file or folder name names, if exactly one."""
    low = text.lower()
    found = {site for pattern, site in _SITE_PATTERNS if pattern.search(low)}
    return found.pop() if len(found) == 1 else None


def normalise_location(value: str) -> str:
    """Lower-case, hyphenated site name (``US-101``, ``us101`` -> ``us-101``), or an error."""
    low = value.strip().lower()
    if low in LOCATIONS:
        return low
    site = site_in(low)
    if site is None:
        raise NgsimError(f"unknown location {value!r}: expected one of {', '.join(LOCATIONS)}")
    return site


def _clock(hhmm: str, suffix: str) -> str:
    return f"{hhmm}{suffix}"


def _to_12h(hhmm: str) -> str:
    """``1600`` -> ``0400pm``; ``0030`` -> ``1230am``."""
    hour, minute = int(hhmm[:2]), hhmm[2:]
    suffix = "am" if hour < 12 else "pm"
    return f"{(hour % 12) or 12:02d}{minute}{suffix}"


def time_range_in(stem: str, site: str | None) -> str | None:
    """The recording's clock range in a file name, as NGSIM writes it (``0400pm-0415pm``)."""
    match = _TIME_RANGE.search(stem.lower())
    if match is None:
        return None
    start, start_sfx, end, end_sfx = match.groups()
    if start_sfx or end_sfx:
        return _clock(start, start_sfx or end_sfx) + "-" + _clock(end, end_sfx or start_sfx)
    if int(start[:2]) > 12 or int(end[:2]) > 12:  # 24-hour clock
        return f"{_to_12h(start)}-{_to_12h(end)}"
    # No am/pm (I-80 ships `0400-0415`): the recording NGSIM has under this name, if one.
    options = [
        name
        for sfx in ("am", "pm")
        if (name := f"{start}{sfx}-{end}{sfx}") in KNOWN_SEGMENTS
        and site in (None, KNOWN_SEGMENTS[name])
    ]
    return options[0] if len(options) == 1 else f"{start}-{end}"


def _stem(file_name: str) -> str:
    name = file_name.rsplit("/", 1)[-1]
    for ext in (".gz", ".txt", ".csv"):
        if name.lower().endswith(ext):
            name = name[: -len(ext)]
    return name


@dataclass(frozen=True)
class SegmentName:
    """Where a per-segment file's segment name came from."""

    segment: str
    location: str


def per_segment_name(
    file_name: str,
    folders: Sequence[str],
    *,
    location: str | None = None,
    segment: str | None = None,
) -> SegmentName:
    """Segment of a per-segment file: from ``segment``/``location``, its name, or its folders.

    ``folders`` are the names of the folders (and archives) holding the file, nearest first.
    """
    stem = _stem(file_name)
    seg_location = None
    seg_name = None
    if segment is not None:
        if "/" in segment:
            seg_location, seg_name = segment.split("/", 1)
            seg_location = normalise_location(seg_location)
        else:
            seg_name = segment
        if not seg_name:
            raise NgsimError(f"--segment {segment!r} has no name after the location")
    if location is not None:
        location = normalise_location(location)
        if seg_location is not None and seg_location != location:
            raise NgsimError(
                f"--segment {segment!r} and --location {location!r} name different sites"
            )
    name_site = site_in(stem)
    folder_site = next((s for f in folders if (s := site_in(f)) is not None), None)
    range_name = time_range_in(stem, location or seg_location or name_site or folder_site)
    if seg_name is None:
        seg_name = range_name or re.sub(r"^(?:.*[-_])?trajectories[-_]", "", stem) or stem
    site = (
        seg_location
        or location
        or name_site
        or (KNOWN_SEGMENTS.get(range_name) if range_name else None)
        or folder_site
    )
    if site is None:
        raise NgsimError(
            f"{file_name}: cannot tell which site this file is from (its name is not one NGSIM"
            " ships and no folder names US-101, I-80, Lankershim or Peachtree): pass --location"
        )
    return SegmentName(segment=f"{site}/{seg_name}", location=site)


@dataclass(frozen=True)
class Recording:
    """Rows of a combined CSV sharing ``(location, global_time - 100 * frame_id)``."""

    location: str
    start: int
    rows: int


def _clock_name(location: str, start_ms: int) -> str:
    zone = ZoneInfo(TIME_ZONES[location])
    rounded = (start_ms + _FIVE_MIN_MS // 2) // _FIVE_MIN_MS * _FIVE_MIN_MS
    begin = datetime.fromtimestamp(rounded / 1000, zone)
    end = begin + _SPAN
    return f"{begin:%I%M%p}-{end:%I%M%p}".lower()


def name_recordings(recordings: Iterable[Recording]) -> dict[tuple[str, int], str]:
    """Name each ``(location, start)`` recording by clock time, else ``r1``, ``r2``... (§1)."""
    by_location: dict[str, list[Recording]] = {}
    for rec in recordings:
        by_location.setdefault(rec.location, []).append(rec)
    names: dict[tuple[str, int], str] = {}
    for location, recs in sorted(by_location.items()):
        recs.sort(key=lambda r: r.start)
        seen: dict[str, Recording] = {}
        n_relative = 0
        for rec in recs:
            if rec.start < EPOCH_MS_MIN:
                n_relative += 1
                name = f"{location}/r{n_relative}"
            else:
                name = f"{location}/{_clock_name(location, rec.start)}"
            if name in seen:
                other = seen[name]
                raise NgsimError(
                    f"two recordings of the combined CSV would both be named {name}: start"
                    f" {other.start} ({other.rows} rows) and start {rec.start} ({rec.rows} rows),"
                    " where start = Global_Time - 100 * Frame_ID"
                )
            seen[name] = rec
            names[(location, rec.start)] = name
    return names
