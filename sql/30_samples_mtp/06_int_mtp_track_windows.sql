-- int_mtp_track_windows: the down-sampled history and future of every row that can be
-- an MTP node, in absolute feet.
-- one row per (segment, vehicle_id, frame) at frames with frame % $mtp_frame_step = 0
-- whose vehicle has every frame t - $history_frames .. t.
-- hist_x/hist_y: frames t - $history_frames, + $history_step_frames, ..., t;
-- fut_x/fut_y: frames t + $future_step_frames, ..., t + $future_frames, null unless the
-- vehicle has every frame up to t + $future_frames. Within a run of consecutive frames
-- the k-th preceding row is frame t - k, so a window of rows is a window of frames.
-- Computed once per vehicle and frame: a vehicle is a node of many samples.
-- task: mtp
-- parameters: $mtp_frame_step, $history_frames, $history_step_frames, $future_frames,
--   $future_step_frames
with

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

track_windows as (
    select
        int_tracks_ordered.segment,
        int_tracks_ordered.vehicle_id,
        int_tracks_ordered.frame_id as frame,
        int_tracks_ordered.run_start_frame,
        int_tracks_ordered.run_end_frame,
        list(int_tracks_ordered.local_x) over past as past_x,
        list(int_tracks_ordered.local_y) over past as past_y,
        list(int_tracks_ordered.local_x) over coming as coming_x,
        list(int_tracks_ordered.local_y) over coming as coming_y
    from int_tracks_ordered
    window
        past as (
            partition by int_tracks_ordered.segment, int_tracks_ordered.vehicle_id
            order by int_tracks_ordered.frame_id
            rows between $history_frames preceding and current row
        ),
        coming as (
            partition by int_tracks_ordered.segment, int_tracks_ordered.vehicle_id
            order by int_tracks_ordered.frame_id
            rows between current row and $future_frames following
        )
    qualify int_tracks_ordered.frame_id % $mtp_frame_step = 0
        and int_tracks_ordered.run_start_frame
            <= int_tracks_ordered.frame_id - $history_frames
),

windows_sampled as (
    select
        track_windows.segment,
        track_windows.vehicle_id,
        track_windows.frame,
        track_windows.past_x[1:$history_frames + 1:$history_step_frames] as hist_x,
        track_windows.past_y[1:$history_frames + 1:$history_step_frames] as hist_y,
        case
            when track_windows.run_end_frame >= track_windows.frame + $future_frames
                then track_windows.coming_x[
                    1 + $future_step_frames:$future_frames + 1:$future_step_frames
                ]
        end as fut_x,
        case
            when track_windows.run_end_frame >= track_windows.frame + $future_frames
                then track_windows.coming_y[
                    1 + $future_step_frames:$future_frames + 1:$future_step_frames
                ]
        end as fut_y
    from track_windows
)

select * from windows_sampled
