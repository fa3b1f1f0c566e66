"""What a CS-LSTM build made of one vehicle: its split, its kept rows and why the rest were not."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ngsim_pipeline.explain import one_vehicle
from ngsim_pipeline.inspect import open_build
from ngsim_pipeline.report import Block, Line, line

# The protocol's label codes (lat_maneuver, lon_maneuver of the shards).
LAT_LABELS = {1: "keep", 2: "left", 3: "right"}
LON_LABELS = {1: "normal", 2: "braking"}


@dataclass(frozen=True)
class DroppedRun:
    """A run of consecutive dropped rows sharing one reason."""

    reason: str
    first_frame: int
    last_frame: int
    rows: int


@dataclass(frozen=True)
class CslstmVehicleExplanation:
    """One vehicle of a CS-LSTM build: split bounds, rows kept and dropped, labels."""

    segment: str
    ds_id: int
    vehicle_id: int
    split: str
    top_id: int
    ul1: int
    ul2: int
    n_rows: int
    first_frame: int
    last_frame: int
    kept: int
    kept_frames: tuple[int, int] | None
    dropped: tuple[DroppedRun, ...]
    lat_counts: dict[int, int]
    lon_counts: dict[int, int]

    def split_rule(self) -> str:
        """e.g. `id 812 <= ul1 = round(0.7 * 1,160) = 812: train`."""
        if self.split == "train":
            return f"id {self.vehicle_id} <= ul1 {self.ul1}"
        if self.split == "val":
            return f"ul1 {self.ul1} < id {self.vehicle_id} <= ul2 {self.ul2}"
        return f"id {self.vehicle_id} > ul2 {self.ul2}"

    def blocks(self) -> list[Block]:
        """The split and its rule, the rows kept and dropped, the kept rows' labels."""
        out: list[Block] = [
            Line(
                (
                    (f"vehicle {self.vehicle_id}", "bold"),
                    (
                        f" in {self.segment} (ds_id {self.ds_id}): {self.split}"
                        f" ({self.split_rule()}; top id {self.top_id:,})",
                        "",
                    ),
                )
            ),
            line(f"  rows: {self.n_rows:,}, frames {self.first_frame} .. {self.last_frame}"),
        ]
        if self.kept_frames:
            first, last = self.kept_frames
            out.append(
                Line((("  ", ""), (f"kept: {self.kept:,} rows, frames {first} .. {last}", "green")))
            )
        else:
            out.append(Line((("  ", ""), ("kept: none", "red"))))
        for run in self.dropped:
            text = (
                f"dropped, {run.reason}: {run.rows:,} row(s), frames"
                f" {run.first_frame} .. {run.last_frame}"
            )
            out.append(Line((("  ", ""), (text, "red"))))
        lat = ", ".join(f"{LAT_LABELS[k]} {n:,}" for k, n in self.lat_counts.items())
        lon = ", ".join(f"{LON_LABELS[k]} {n:,}" for k, n in self.lon_counts.items())
        if self.kept:
            out.append(line(f"  labels of kept rows: lateral {lat}; longitudinal {lon}"))
        return out


def explain_cslstm_vehicle(
    build_dir: str | Path, vehicle_id: int, segment: str | None = None
) -> CslstmVehicleExplanation:
    """The split, kept rows and dropped rows (with reasons) of one vehicle of a cslstm build."""
    with open_build(build_dir) as built:
        found = built.sql(
            "select s.segment, v.* from int_cslstm_vehicle_splits v"
            " join stg_cslstm_segments s using (ds_id)"
            " where v.vehicle_id = $vehicle_id and ($segment is null or s.segment = $segment)"
            " order by v.ds_id",
            {"vehicle_id": vehicle_id, "segment": segment},
        )
        v = one_vehicle(found, vehicle_id, segment)
        key = {"ds_id": v["ds_id"], "vehicle_id": vehicle_id}
        rows = built.sql(
            "select r.frame, r.n_rows, k.is_kept, k.drop_reason, l.lat_maneuver, l.lon_maneuver"
            " from int_cslstm_rows r join int_cslstm_kept k using (ds_id, vehicle_id, frame)"
            " join int_cslstm_labels l using (ds_id, vehicle_id, frame)"
            " where r.ds_id = $ds_id and r.vehicle_id = $vehicle_id order by r.frame",
            key,
        )
    frames = rows["frame"].to_list()
    kept = rows.filter(rows["is_kept"])
    dropped: list[DroppedRun] = []
    for frame, reason in zip(frames, rows["drop_reason"].to_list(), strict=True):
        if reason is None:
            continue
        last = dropped[-1] if dropped else None
        if last is not None and last.reason == reason and last.rows + last.first_frame == frame:
            dropped[-1] = DroppedRun(reason, last.first_frame, frame, last.rows + 1)
        else:
            dropped.append(DroppedRun(reason, frame, frame, 1))

    def counts(column: str) -> dict[int, int]:
        values = kept[column].to_list()
        return {code: values.count(code) for code in sorted(set(values))}

    return CslstmVehicleExplanation(
        segment=v["segment"],
        ds_id=int(v["ds_id"]),
        vehicle_id=vehicle_id,
        split=v["split"],
        top_id=int(v["top_id"]),
        ul1=int(v["ul1"]),
        ul2=int(v["ul2"]),
        n_rows=len(frames),
        first_frame=frames[0],
        last_frame=frames[-1],
        kept=kept.height,
        kept_frames=(kept["frame"].min(), kept["frame"].max()) if kept.height else None,
        dropped=tuple(dropped),
        lat_counts=counts("lat_maneuver"),
        lon_counts=counts("lon_maneuver"),
    )
