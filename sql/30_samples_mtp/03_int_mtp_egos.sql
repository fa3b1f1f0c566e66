-- int_mtp_egos: the frames at which a vehicle may be an MTP ego (docs/mtp.md, 1).
-- one row per (segment, ego_id, frame); ego_row its row in int_mtp_track_rows.
-- Every row at a frame with frame % $mtp_frame_step = 0 whose vehicle has every frame
-- t - $history_frames .. t and t + 1 .. t + $future_frames; any lane.
-- task: mtp
-- parameters: $mtp_frame_step, $history_frames, $future_frames
with

int_mtp_track_rows as not materialized (
    select * from int_mtp_track_rows
),

egos as (
    select
        int_mtp_track_rows.segment,
        int_mtp_track_rows.vehicle_id as ego_id,
        int_mtp_track_rows.frame,
        int_mtp_track_rows.local_x as origin_x,
        int_mtp_track_rows.local_y as origin_y,
        int_mtp_track_rows.track_row as ego_row
    from int_mtp_track_rows
    where int_mtp_track_rows.frame % $mtp_frame_step = 0
        and int_mtp_track_rows.run_start_frame <= int_mtp_track_rows.frame - $history_frames
        and int_mtp_track_rows.run_end_frame >= int_mtp_track_rows.frame + $future_frames
)

select * from egos
