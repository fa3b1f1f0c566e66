-- int_mtp_surrounding_ranked: the surrounding vehicles of every ego frame
-- (docs/mtp.md, 4), keyed by the ego's row only (int_mtp_surrounding adds the sample's
-- segment, ego_id and frame).
-- one row per (ego_row, vehicle_id); vehicle_row the vehicle's row at t in
-- int_mtp_track_rows.
-- The slots 1-8 at t of every target, with every frame t - h .. t (int_mtp_row_slots),
-- neither the ego nor a target, each vehicle once, numbered by first appearance
-- (target position, then slot); the first $mtp_max_surrounding are kept (is_kept).
-- task: mtp
-- parameters: $mtp_max_surrounding
with

int_mtp_ego_slots as not materialized (
    select * from int_mtp_ego_slots
),

int_mtp_row_slots as not materialized (
    select * from int_mtp_row_slots
),

targets as (
    select int_mtp_ego_slots.*
    from int_mtp_ego_slots
    where int_mtp_ego_slots.is_target
),

candidates_with_history as (
    select
        targets.ego_row,
        targets.target_position,
        int_mtp_row_slots.slot,
        int_mtp_row_slots.slot_vehicle_id as vehicle_id,
        int_mtp_row_slots.slot_row as vehicle_row
    from targets
    inner join int_mtp_row_slots
        on targets.target_row = int_mtp_row_slots.track_row
        and int_mtp_row_slots.slot_vehicle_id <> 0
        and int_mtp_row_slots.slot_has_history
),

not_ego_or_target as (
    select candidates_with_history.*
    from candidates_with_history
    anti join targets
        on candidates_with_history.ego_row = targets.ego_row
        and candidates_with_history.vehicle_id = targets.vehicle_id
    -- not the ego: the same vehicle at the same frame is the same row
    where candidates_with_history.vehicle_row <> candidates_with_history.ego_row
),

first_appearances as (
    select
        not_ego_or_target.ego_row,
        not_ego_or_target.vehicle_id,
        min(not_ego_or_target.target_position * 9 + not_ego_or_target.slot) as appearance,
        any_value(not_ego_or_target.vehicle_row) as vehicle_row
    from not_ego_or_target
    group by not_ego_or_target.ego_row, not_ego_or_target.vehicle_id
),

surrounding_numbered as (
    select
        first_appearances.*,
        row_number() over (
            partition by first_appearances.ego_row
            order by first_appearances.appearance
        ) as surrounding_rank
    from first_appearances
),

surrounding as (
    select
        surrounding_numbered.ego_row,
        surrounding_numbered.vehicle_id,
        surrounding_numbered.surrounding_rank,
        surrounding_numbered.surrounding_rank <= $mtp_max_surrounding as is_kept,
        surrounding_numbered.vehicle_row
    from surrounding_numbered
)

select * from surrounding
