-- int_candidates: the candidate current frames of every target (docs/selection.md §3), with the
-- target's own row at that frame and whether its history and future are complete.
-- one row per (segment, target_id, frame).
-- Candidates: t in [lc - $candidate_half_window_frames, lc + $candidate_half_window_frames)
-- intersected with the target's [first_frame, last_frame). A target without a row
-- at t (a gap in its track) has no lane there, so it gets no slots.
-- parameters: $candidate_half_window_frames, $history_frames, $future_frames
with

int_targets_selected as not materialized (
    select * from int_targets_selected
),

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

candidate_frames as (
    select
        int_targets_selected.segment,
        int_targets_selected.vehicle_id as target_id,
        unnest(
            range(
                greatest(
                    int_targets_selected.lc_frame - $candidate_half_window_frames,
                    int_targets_selected.first_frame
                ),
                least(
                    int_targets_selected.lc_frame + $candidate_half_window_frames,
                    int_targets_selected.last_frame
                )
            )
        )::integer as frame,
        int_targets_selected.lc_frame,
        int_targets_selected.lc_direction
    from int_targets_selected
    where int_targets_selected.is_target
),

candidates as (
    select
        candidate_frames.*,
        int_tracks_ordered.frame_id is not null as has_target_row,
        int_tracks_ordered.lane_id,
        int_tracks_ordered.local_x,
        int_tracks_ordered.local_y,
        int_tracks_ordered.preceding,
        int_tracks_ordered.following,
        coalesce(
            int_tracks_ordered.run_start_frame <= candidate_frames.frame - $history_frames,
            false
        ) as has_target_history,
        coalesce(
            int_tracks_ordered.run_end_frame >= candidate_frames.frame + $future_frames,
            false
        ) as has_target_future
    from candidate_frames
    left join int_tracks_ordered
        on candidate_frames.segment = int_tracks_ordered.segment
        and candidate_frames.target_id = int_tracks_ordered.vehicle_id
        and candidate_frames.frame = int_tracks_ordered.frame_id
)

select * from candidates
