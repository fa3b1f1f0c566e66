-- int_mtp_egos: the frames at which a vehicle may be an MTP ego (docs/mtp.md, 1).
-- one row per (segment, ego_id, frame).
-- Every row at a frame with frame % $mtp_frame_step = 0 whose vehicle has every frame
-- t - $history_frames .. t and t + 1 .. t + $future_frames; any lane.
-- task: mtp
-- parameters: $mtp_frame_step, $history_frames, $future_frames
with

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

egos as (
    select
        int_tracks_ordered.segment,
        int_tracks_ordered.vehicle_id as ego_id,
        int_tracks_ordered.frame_id as frame,
        int_tracks_ordered.local_x as origin_x,
        int_tracks_ordered.local_y as origin_y
    from int_tracks_ordered
    where int_tracks_ordered.frame_id % $mtp_frame_step = 0
        and int_tracks_ordered.run_start_frame
            <= int_tracks_ordered.frame_id - $history_frames
        and int_tracks_ordered.run_end_frame
            >= int_tracks_ordered.frame_id + $future_frames
)

select * from egos
