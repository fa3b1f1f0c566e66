-- int_targets_selected: the five target criteria of docs/selection.md §2 for every vehicle, the
-- first one that rejected it, and whether it is a target.
-- one row per (segment, vehicle_id).
-- parameters: $max_lane_id, $required_lane_changes, $min_track_length_ft,
--   $lc_local_y_min_ft, $lc_local_y_max_ft, $min_lateral_move_ft
with

int_vehicles_summarised as not materialized (
    select * from int_vehicles_summarised
),

criteria as (
    select
        int_vehicles_summarised.*,
        -- T1 never on a ramp
        int_vehicles_summarised.max_lane_id <= $max_lane_id as passes_t1,
        -- T2 exactly one lane change
        int_vehicles_summarised.n_lane_changes = $required_lane_changes as passes_t2,
        -- T3 long enough ("at least", so >=)
        int_vehicles_summarised.track_length_ft >= $min_track_length_ft as passes_t3,
        -- T4 lane change inside the study area (inclusive)
        coalesce(
            int_vehicles_summarised.lc_local_y
            between $lc_local_y_min_ft and $lc_local_y_max_ft,
            false
        ) as passes_t4,
        -- T5 an obvious lane change (strictly more than the threshold)
        coalesce(
            int_vehicles_summarised.lateral_range_ft > $min_lateral_move_ft, false
        ) as passes_t5
    from int_vehicles_summarised
),

targets_selected as (
    select
        criteria.*,
        case
            when not criteria.passes_t1 then 'T1'
            when not criteria.passes_t2 then 'T2'
            when not criteria.passes_t3 then 'T3'
            when not criteria.passes_t4 then 'T4'
            when not criteria.passes_t5 then 'T5'
        end as first_failed_criterion,
        (
            criteria.passes_t1
            and criteria.passes_t2
            and criteria.passes_t3
            and criteria.passes_t4
            and criteria.passes_t5
        ) as is_target
    from criteria
)

select * from targets_selected
