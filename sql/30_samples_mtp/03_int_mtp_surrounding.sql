-- int_mtp_surrounding: the surrounding vehicles of every ego frame (docs/mtp.md, 4).
-- one row per (segment, ego_id, frame, vehicle_id).
-- The slots 1-8 at t of every target, with every frame t - $history_frames .. t,
-- neither the ego nor a target, each vehicle once, numbered by first appearance
-- (target position, then slot); the first $mtp_max_surrounding are kept (is_kept).
-- task: mtp
-- parameters: $history_frames, $mtp_max_surrounding
with

int_mtp_targets as not materialized (
    select * from int_mtp_targets
),

int_slots as not materialized (
    select * from int_slots
),

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

targets as (
    select int_mtp_targets.*
    from int_mtp_targets
    where int_mtp_targets.is_target
),

target_slots as (
    select
        targets.segment,
        targets.ego_id,
        targets.frame,
        targets.target_position,
        int_slots.slot,
        int_slots.slot_vehicle_id as vehicle_id
    from targets
    inner join int_slots
        on targets.segment = int_slots.segment
        and targets.vehicle_id = int_slots.vehicle_id
        and targets.frame = int_slots.frame
        and int_slots.slot > 0
        and int_slots.slot_vehicle_id <> 0
),

not_ego_or_target as (
    select target_slots.*
    from target_slots
    anti join targets
        on target_slots.segment = targets.segment
        and target_slots.ego_id = targets.ego_id
        and target_slots.frame = targets.frame
        and target_slots.vehicle_id = targets.vehicle_id
    where target_slots.vehicle_id <> target_slots.ego_id
),

candidates_with_history as (
    select not_ego_or_target.*
    from not_ego_or_target
    semi join int_tracks_ordered
        on not_ego_or_target.segment = int_tracks_ordered.segment
        and not_ego_or_target.vehicle_id = int_tracks_ordered.vehicle_id
        and not_ego_or_target.frame = int_tracks_ordered.frame_id
        and int_tracks_ordered.run_start_frame
            <= not_ego_or_target.frame - $history_frames
),

first_appearances as (
    select
        candidates_with_history.segment,
        candidates_with_history.ego_id,
        candidates_with_history.frame,
        candidates_with_history.vehicle_id,
        min(
            candidates_with_history.target_position * 9 + candidates_with_history.slot
        ) as appearance
    from candidates_with_history
    group by all
),

surrounding_numbered as (
    select
        first_appearances.segment,
        first_appearances.ego_id,
        first_appearances.frame,
        first_appearances.vehicle_id,
        row_number() over (
            partition by
                first_appearances.segment,
                first_appearances.ego_id,
                first_appearances.frame
            order by first_appearances.appearance
        ) as surrounding_rank
    from first_appearances
),

surrounding as (
    select
        surrounding_numbered.*,
        surrounding_numbered.surrounding_rank <= $mtp_max_surrounding as is_kept
    from surrounding_numbered
)

select * from surrounding
