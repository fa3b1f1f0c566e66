-- int_slot_requests: the rows whose neighbour slots the task needs, with what the
-- slot rules read from them.
-- one row per (segment, vehicle_id, frame).
-- stp: the candidates of the targets that have a row at t.
-- mtp: every row at a frame with frame % $mtp_frame_step = 0 (egos and their targets).
-- parameters: $task, $mtp_frame_step
with

int_candidates as not materialized (
    select * from int_candidates
),

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

stp_requests as (
    select
        int_candidates.segment,
        int_candidates.target_id as vehicle_id,
        int_candidates.frame,
        int_candidates.lane_id,
        int_candidates.local_y,
        int_candidates.preceding,
        int_candidates.following
    from int_candidates
    where $task = 'stp' and int_candidates.has_target_row
),

mtp_requests as (
    select
        int_tracks_ordered.segment,
        int_tracks_ordered.vehicle_id,
        int_tracks_ordered.frame_id as frame,
        int_tracks_ordered.lane_id,
        int_tracks_ordered.local_y,
        int_tracks_ordered.preceding,
        int_tracks_ordered.following
    from int_tracks_ordered
    where $task = 'mtp' and int_tracks_ordered.frame_id % $mtp_frame_step = 0
),

slot_requests as (
    select * from stp_requests
    union all
    select * from mtp_requests
)

select * from slot_requests
