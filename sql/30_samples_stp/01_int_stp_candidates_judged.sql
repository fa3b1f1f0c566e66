-- int_stp_candidates_judged: every candidate, whether it became a sample, and why not.
-- one row per (segment, target_id, frame).
-- A candidate is a sample when the target has every frame t - $history_frames .. t
-- and t + 1 .. t + $future_frames, and every non-empty neighbour slot has every frame
-- t - $history_frames .. t (docs/selection.md §3). The first failing rule, in that order, is its
-- reject_reason: target_missing_at_t, target_history, target_future,
-- neighbour_missing_at_t (a slot id with no row at t: an NGSIM data fault),
-- neighbour_history.
-- task: stp
-- parameters: $history_frames
with

int_candidates as not materialized (
    select * from int_candidates
),

int_slots as not materialized (
    select * from int_slots
),

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

neighbours_checked as (
    select
        int_slots.segment,
        int_slots.vehicle_id as target_id,
        int_slots.frame,
        int_slots.slot,
        int_slots.slot_vehicle_id,
        int_tracks_ordered.frame_id is not null as has_row_at_t,
        coalesce(
            int_tracks_ordered.run_start_frame <= int_slots.frame - $history_frames, false
        ) as has_history
    from int_slots
    left join int_tracks_ordered
        on int_slots.segment = int_tracks_ordered.segment
        and int_slots.slot_vehicle_id = int_tracks_ordered.vehicle_id
        and int_slots.frame = int_tracks_ordered.frame_id
    where int_slots.slot > 0 and int_slots.slot_vehicle_id <> 0
),

neighbour_counts as (
    select
        neighbours_checked.segment,
        neighbours_checked.target_id,
        neighbours_checked.frame,
        count(*) as n_neighbours,
        count(*) filter (where not neighbours_checked.has_row_at_t)
            as n_neighbours_missing_at_t,
        count(*) filter (
            where neighbours_checked.has_row_at_t and not neighbours_checked.has_history
        ) as n_neighbours_short_history
    from neighbours_checked
    group by all
),

candidates_judged as (
    select
        int_candidates.segment,
        int_candidates.target_id,
        int_candidates.frame,
        int_candidates.lc_frame,
        int_candidates.lc_direction,
        int_candidates.has_target_row,
        int_candidates.has_target_history,
        int_candidates.has_target_future,
        coalesce(neighbour_counts.n_neighbours, 0) as n_neighbours,
        coalesce(neighbour_counts.n_neighbours_missing_at_t, 0)
            as n_neighbours_missing_at_t,
        coalesce(neighbour_counts.n_neighbours_short_history, 0)
            as n_neighbours_short_history,
        case
            when not int_candidates.has_target_row then 'target_missing_at_t'
            when not int_candidates.has_target_history then 'target_history'
            when not int_candidates.has_target_future then 'target_future'
            when coalesce(neighbour_counts.n_neighbours_missing_at_t, 0) > 0
                then 'neighbour_missing_at_t'
            when coalesce(neighbour_counts.n_neighbours_short_history, 0) > 0
                then 'neighbour_history'
        end as reject_reason
    from int_candidates
    left join neighbour_counts
        on int_candidates.segment = neighbour_counts.segment
        and int_candidates.target_id = neighbour_counts.target_id
        and int_candidates.frame = neighbour_counts.frame
),

candidates_flagged as (
    select
        candidates_judged.*,
        candidates_judged.reject_reason is null as is_sample
    from candidates_judged
)

select * from candidates_flagged
