"""Which files to read: each candidate's shape and segment, one of two twins, what is skipped."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import PurePosixPath

from ngsim_pipeline.errors import InputError, NgsimError
from ngsim_pipeline.sources.archives import Candidate
from ngsim_pipeline.sources.detect import NotNgsim, Shape, detect
from ngsim_pipeline.sources.segments import per_segment_name

TWINS = ("txt", "csv")


@dataclass(frozen=True)
class Planned:
    """One file to read: where it is, its shape, and the recording it holds (if its name says)."""

    cand: Candidate
    shape: Shape
    segment: str | None  # None for a combined CSV: its segments come from the data
    location: str | None


def _stem_key(name: str) -> tuple[str, str]:
    """(folder, stem) of a file name, to pair a per-segment `.txt` with its `.csv` twin."""
    path = PurePosixPath(name.replace(":", "/"))
    stem = path.name.lower().removesuffix(".gz").removesuffix(".txt").removesuffix(".csv")
    return (str(path.parent), stem)


def _shaped(candidates: list[Candidate], skipped: list[str]) -> list[tuple[Candidate, Shape]]:
    """Each candidate with its shape; a file inside a container that is not NGSIM is skipped."""
    shaped: list[tuple[Candidate, Shape]] = []
    for cand in candidates:
        if cand.skip is not None:  # a zip member told from its first bytes, not extracted
            skipped.append(f"{cand.name} ({cand.skip})")
            continue
        try:
            shape = detect(cand.path, cand.shown)
        except NotNgsim as exc:
            if cand.in_container:
                skipped.append(f"{cand.name} ({exc})")
                continue
            raise InputError(cand.shown, f"not an NGSIM file: {exc}") from None
        except OSError as exc:
            raise InputError(cand.shown, f"cannot be read ({exc.strerror or exc})") from None
        shaped.append((cand, shape))
    return shaped


def _without_twins(
    shaped: list[tuple[Candidate, Shape]], twin: str, skipped: list[str]
) -> list[tuple[Candidate, Shape]]:
    """Of a segment's two twins inside a container, only the ``twin`` one."""
    # NGSIM's zips hold each segment twice, as .txt and .csv: read one of them (the complete
    # original text by default; the CSVs are cut at a spreadsheet's row limit).
    if twin not in TWINS:
        raise NgsimError(f"--twin expects txt or csv, got {twin!r}")
    other = "csv" if twin == "txt" else "txt"
    chosen = {_stem_key(c.name): c.name for c, s in shaped if s.kind == twin and c.in_container}
    kept: list[tuple[Candidate, Shape]] = []
    for cand, shape in shaped:
        read = chosen.get(_stem_key(cand.name)) if shape.kind == other else None
        if read is not None and cand.in_container:
            skipped.append(f"{cand.name} (twin of {read}, which is read)")
        else:
            kept.append((cand, shape))
    return kept


def plan(
    candidates: list[Candidate], location: str | None, segment: str | None, twin: str = "txt"
) -> tuple[list[Planned], list[str]]:
    """Shape and segment of every candidate; what is skipped, and why.

    Of a segment's two twins inside a container, only the ``twin`` one is read.
    """
    skipped: list[str] = []
    kept = _without_twins(_shaped(candidates, skipped), twin, skipped)
    if not kept:
        listed = "; ".join(skipped) if skipped else "nothing found"
        raise NgsimError(f"no NGSIM file among the inputs ({listed})")
    per_segment = [c for c, s in kept if s.kind != "combined"]
    if segment is not None:
        combined = [c.name for c, s in kept if s.kind == "combined"]
        if combined:
            raise NgsimError(
                f"--segment does not apply to the combined CSV {combined[0]}: its recordings"
                " are told apart by their data"
            )
        if len(per_segment) > 1:
            raise NgsimError(
                f"--segment names one recording, but {len(per_segment)} files were given"
            )
    planned: list[Planned] = []
    for cand, shape in kept:
        if shape.kind == "combined":
            planned.append(Planned(cand, shape, None, location))
            continue
        named = per_segment_name(
            cand.name.rsplit(":", 1)[-1], cand.folders, location=location, segment=segment
        )
        planned.append(Planned(cand, shape, named.segment, named.location))
    return planned, skipped


def check_one_shape(planned: list[Planned], recordings: dict[tuple[str, int], str]) -> dict:
    """The shape each segment comes from; an error when one segment comes in two shapes."""
    shapes: dict[str, set[str]] = {}
    for item in planned:
        if item.segment is not None:
            shapes.setdefault(item.segment, set()).add(item.shape.kind)
    for name in recordings.values():
        shapes.setdefault(name, set()).add("combined")
    for seg, kinds in shapes.items():
        if len(kinds) > 1:
            raise NgsimError(
                f"segment {seg} comes from inputs of different shapes ({', '.join(sorted(kinds))}):"
                " pass one of them"
            )
    return {seg: kinds.pop() for seg, kinds in shapes.items()}


def in_final_order(planned: list[Planned]) -> bool:
    """Whether files, read in turn, can give rows already in ``tracks`` order.

    True when there is no combined CSV and each file is a later segment than the one before;
    then only the order inside each file is left to check (NGSIM ships it sorted).
    """
    segments = [p.segment for p in planned]
    if any(seg is None for seg in segments):
        return False
    return all(a < b for a, b in zip(segments, segments[1:], strict=False))
