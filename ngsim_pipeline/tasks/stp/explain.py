"""Why one vehicle was or was not selected (T1-T5), and what became of its candidate frames."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ngsim_pipeline.explain import one_vehicle
from ngsim_pipeline.inspect import Build, open_build
from ngsim_pipeline.report import Block, Line, line
from ngsim_pipeline.sources.integrity import RUNS


@dataclass(frozen=True)
class CriterionCheck:
    """One target criterion: what was measured against which threshold, and the verdict."""

    code: str
    name: str
    measured: str
    rule: str
    passed: bool | None  # None: cannot be measured (no lane change)

    @property
    def verdict(self) -> str:
        """'pass', 'fail' or 'n/a'."""
        return {True: "pass", False: "fail", None: "n/a"}[self.passed]

    def line(self) -> str:
        """e.g. `T3 track length 1,183.4 ft >= 1,000 ft: pass`."""
        return f"{self.code} {self.name} {self.measured} {self.rule}: {self.verdict}"


@dataclass(frozen=True)
class IdRun:
    """One run of an NGSIM id (sources/integrity.py): its frames, rows and id in the build."""

    id_run: int
    track_id: int
    first_frame: int
    last_frame: int
    n_rows: int
    total_frames: int
    starts_after: str  # "start", "gap" or "backward step"
    step_frames: int | None  # frames from the previous run's last row (None for the first)

    def line(self) -> str:
        """e.g. `run 2 (after a gap of 37 frames): frames 900-1,400, 501 rows, ...`."""
        how = ""
        if self.starts_after == "gap":
            how = f" (after a gap of {self.step_frames:,} frames)"
        elif self.starts_after == "backward step":
            how = " (after a step back in time in the file)"
        return f"run {self.id_run}{how}: {self.span()}, id {self.track_id} in this build"

    def span(self) -> str:
        """e.g. `frames 900-1,400, 501 rows, Total_Frames 501`."""
        return (
            f"frames {self.first_frame:,}-{self.last_frame:,}, {self.n_rows:,} rows,"
            f" Total_Frames {self.total_frames:,}"
        )


@dataclass(frozen=True)
class VehicleExplanation:
    """Everything the build decided about one vehicle."""

    segment: str
    vehicle_id: int
    criteria: tuple[CriterionCheck, ...]
    first_failed: str | None
    lane_change: str | None
    candidates: int
    samples: int
    rejected: dict[str, int]
    samples_by_split: dict[str, int]
    id_runs: tuple[IdRun, ...] = ()  # the NGSIM id's runs; () where the build has no id_runs

    @property
    def is_target(self) -> bool:
        """Whether the vehicle passed all five criteria."""
        return self.first_failed is None

    def blocks(self) -> list[Block]:
        """Each criterion with its verdict, the id's runs, the lane change, the candidates."""
        verdict = (
            "a target" if self.is_target else f"not a target (first failed: {self.first_failed})"
        )
        out: list[Block] = [
            Line(((f"vehicle {self.vehicle_id}", "bold"), (f" in {self.segment}: {verdict}", "")))
        ]
        for check in self.criteria:
            style = _VERDICT_STYLES[check.verdict]
            out.append(Line((("  ", ""), (check.line(), style)), highlight=False))
        runs = self.id_runs
        if len(runs) > 1:
            out.append(
                Line(
                    (
                        ("  ", ""),
                        (
                            f"id {runs[0].track_id} has {len(runs)} runs in {self.segment}"
                            " (one id for several vehicles?):",
                            "yellow",
                        ),
                    )
                )
            )
            out.extend(line(f"    {run.line()}", highlight=False) for run in runs)
        elif runs:
            out.append(line(f"  rows: one run, {runs[0].span()}", highlight=False))
        if self.lane_change:
            out.append(line(f"  lane change: {self.lane_change}"))
        if self.is_target:
            out.append(line(f"  candidate frames: {self.candidates:,}, samples: {self.samples:,}"))
            for reason, n in sorted(self.rejected.items()):
                out.append(line(f"    rejected, {reason.replace('_', ' ')}: {n:,}"))
            if self.samples_by_split:
                split = ", ".join(f"{k} {v:,}" for k, v in self.samples_by_split.items())
                out.append(line(f"  samples by split: {split}"))
        return out


_VERDICT_STYLES = {"pass": "green", "fail": "red", "n/a": "dim"}


def _ft(value: float) -> str:
    return f"{value:,.1f} ft"


def _num(value: float) -> str:
    return f"{value:,.10g}"


def explain_vehicle(
    build_dir: str | Path, vehicle_id: int, segment: str | None = None
) -> VehicleExplanation:
    """Each criterion of docs/selection.md §2 measured for one vehicle, and its candidates' fate."""
    with open_build(build_dir) as built:
        params = built.params
        rows = built.sql(
            "select * from int_targets_selected where vehicle_id = $vehicle_id"
            " and ($segment is null or segment = $segment) order by segment",
            {"vehicle_id": vehicle_id, "segment": segment},
        )
        v = one_vehicle(rows, vehicle_id, segment)
        window = params.lateral_window_frames
        has_lc = v["lc_frame"] is not None
        criteria = (
            CriterionCheck(
                "T1",
                "never on a ramp: highest lane id",
                str(v["max_lane_id"]),
                f"<= {params.max_lane_id}",
                v["passes_t1"],
            ),
            CriterionCheck(
                "T2",
                "lane changes",
                str(v["n_lane_changes"]),
                f"== {params.required_lane_changes}",
                v["passes_t2"],
            ),
            CriterionCheck(
                "T3",
                "track length",
                _ft(v["track_length_ft"]),
                f">= {_num(params.min_track_length_ft)} ft",
                v["passes_t3"],
            ),
            CriterionCheck(
                "T4",
                "local_y at the lane change",
                _ft(v["lc_local_y"]) if has_lc else "(no lane change)",
                f"in [{_num(params.lc_local_y_min_ft)}, {_num(params.lc_local_y_max_ft)}] ft",
                v["passes_t4"] if has_lc else None,
            ),
            CriterionCheck(
                "T5",
                f"lateral move over frames [lc - {window}, lc + {window})",
                _ft(v["lateral_range_ft"]) if has_lc else "(no lane change)",
                f"> {_num(params.min_lateral_move_ft)} ft",
                v["passes_t5"] if has_lc else None,
            ),
        )
        lane_change = None
        if has_lc:
            lane_change = (
                f"frame {v['lc_frame']}: lane {v['lc_from_lane_id']} -> {v['lc_to_lane_id']}"
                f" ({v['lc_direction']})"
            )
            if v["n_lane_changes"] > 1:
                lane_change += f", the first of {v['n_lane_changes']}"
        outcomes = built.sql(
            "select coalesce(reject_reason, 'sample') as outcome, count(*) as n"
            " from int_stp_candidates_judged where segment = $segment and target_id = $vehicle_id"
            " group by 1 order by 1",
            {"segment": v["segment"], "vehicle_id": vehicle_id},
        )
        by_outcome = dict(zip(outcomes["outcome"].to_list(), outcomes["n"].to_list(), strict=True))
        splits = built.sql(
            "select split, count(*) as n from int_stp_samples"
            " where segment = $segment and target_id = $vehicle_id group by 1 order by 1",
            {"segment": v["segment"], "vehicle_id": vehicle_id},
        )
        id_runs = _id_runs(built, v["segment"], vehicle_id)
    n_samples = by_outcome.pop("sample", 0)
    return VehicleExplanation(
        segment=v["segment"],
        vehicle_id=vehicle_id,
        criteria=criteria,
        first_failed=v["first_failed_criterion"],
        lane_change=lane_change,
        candidates=n_samples + sum(by_outcome.values()),
        samples=n_samples,
        rejected=by_outcome,
        samples_by_split=dict(zip(splits["split"].to_list(), splits["n"].to_list(), strict=True)),
        id_runs=id_runs,
    )


def _id_runs(built: Build, segment: str, track_id: int) -> tuple[IdRun, ...]:
    """All runs of the NGSIM id behind ``track_id`` (itself one run of it when ids were split)."""
    if RUNS not in {row[0] for row in built.con.execute("show tables").fetchall()}:
        return ()
    runs = built.sql(
        f"select * exclude (segment, vehicle_id) from {RUNS} where segment = $segment"
        f" and vehicle_id = (select vehicle_id from {RUNS} where segment = $segment"
        " and track_id = $track_id limit 1) order by id_run",
        {"segment": segment, "track_id": track_id},
    )
    return tuple(IdRun(**row) for row in runs.iter_rows(named=True))
