-- int_stp_track_rows: the rows the STP shard arrays are read from, numbered (docs/selection.md §5).
-- one row per (segment, vehicle_id, frame) of every run of frames that holds a
-- non-empty slot's vehicle of an STP sample at the sample's frame t; track_row = 0, 1,
-- 2, ... in (segment, vehicle_id, frame) order.
-- Within a run of consecutive frames the k-th row before a row is frame t - k, and a
-- sample's slots have every frame of their history (and its target every frame of its
-- future) in the run that holds t (int_stp_candidates_judged): the shard writer gathers
-- histories and futures from these rows by index.
-- A row's number is its run's first row plus frame - run_start_frame, the runs numbered
-- in order: a window over the runs, no sort of the rows.
-- task: stp
-- inspected as: view
-- parameters: none
with

int_stp_candidates_judged as not materialized (
    select * from int_stp_candidates_judged
),

int_slots as not materialized (
    select * from int_slots
),

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

slots_read as (
    -- every (vehicle, t) that a sample's non-empty slot holds
    select distinct
        int_slots.segment,
        int_slots.slot_vehicle_id as vehicle_id,
        int_slots.frame
    from int_slots
    semi join int_stp_candidates_judged
        on int_slots.segment = int_stp_candidates_judged.segment
        and int_slots.vehicle_id = int_stp_candidates_judged.target_id
        and int_slots.frame = int_stp_candidates_judged.frame
        and int_stp_candidates_judged.is_sample
    where int_slots.slot_vehicle_id <> 0
),

runs_read as (
    select distinct
        int_tracks_ordered.segment,
        int_tracks_ordered.vehicle_id,
        int_tracks_ordered.run_start_frame,
        int_tracks_ordered.run_end_frame
    from int_tracks_ordered
    semi join slots_read
        on int_tracks_ordered.segment = slots_read.segment
        and int_tracks_ordered.vehicle_id = slots_read.vehicle_id
        and int_tracks_ordered.frame_id = slots_read.frame
),

runs_numbered as (
    select
        runs_read.segment,
        runs_read.vehicle_id,
        runs_read.run_start_frame,
        (
            sum(runs_read.run_end_frame - runs_read.run_start_frame + 1)
                over (
                    order by runs_read.segment, runs_read.vehicle_id, runs_read.run_start_frame
                    rows between unbounded preceding and current row
                )
            - (runs_read.run_end_frame - runs_read.run_start_frame + 1)
        )::bigint as first_row
    from runs_read
),

track_rows as (
    select
        runs_numbered.first_row + int_tracks_ordered.frame_id - runs_numbered.run_start_frame
            as track_row,
        int_tracks_ordered.segment,
        int_tracks_ordered.vehicle_id,
        int_tracks_ordered.frame_id as frame,
        int_tracks_ordered.lane_id,
        int_tracks_ordered.local_x,
        int_tracks_ordered.local_y,
        int_tracks_ordered.v_length,
        int_tracks_ordered.v_width
    from int_tracks_ordered
    inner join runs_numbered
        on int_tracks_ordered.segment = runs_numbered.segment
        and int_tracks_ordered.vehicle_id = runs_numbered.vehicle_id
        and int_tracks_ordered.run_start_frame = runs_numbered.run_start_frame
)

select * from track_rows
