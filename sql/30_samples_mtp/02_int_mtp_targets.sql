-- int_mtp_targets: the ego's slots 1-8 at t and which of them are targets
-- (docs/mtp.md, 2).
-- one row per (segment, ego_id, frame, target_position), positions 1-8.
-- A slot's vehicle is a target when it has every frame t - $history_frames .. t and
-- t + 1 .. t + $future_frames, and it is not already in a lower slot of the ego.
-- The ego itself (in a neighbour's slot of its own slots) is never its own target.
-- not_target_reason says why not: empty, ego, duplicate, no_row_at_t, history, future.
-- task: mtp
-- parameters: $history_frames, $future_frames
with

int_mtp_egos as not materialized (
    select * from int_mtp_egos
),

int_slots as not materialized (
    select * from int_slots
),

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

ego_slots as (
    select
        int_mtp_egos.segment,
        int_mtp_egos.ego_id,
        int_mtp_egos.frame,
        int_slots.slot as target_position,
        int_slots.slot_vehicle_id as vehicle_id,
        int_slots.slot_vehicle_id <> 0
        and int_slots.slot > min(int_slots.slot) over (
            partition by
                int_mtp_egos.segment,
                int_mtp_egos.ego_id,
                int_mtp_egos.frame,
                int_slots.slot_vehicle_id
        ) as is_duplicate
    from int_mtp_egos
    inner join int_slots
        on int_mtp_egos.segment = int_slots.segment
        and int_mtp_egos.ego_id = int_slots.vehicle_id
        and int_mtp_egos.frame = int_slots.frame
        and int_slots.slot > 0
),

slots_checked as (
    select
        ego_slots.*,
        case
            when ego_slots.vehicle_id = 0 then 'empty'
            when ego_slots.vehicle_id = ego_slots.ego_id then 'ego'
            when ego_slots.is_duplicate then 'duplicate'
            when int_tracks_ordered.frame_id is null then 'no_row_at_t'
            when int_tracks_ordered.run_start_frame > ego_slots.frame - $history_frames
                then 'history'
            when int_tracks_ordered.run_end_frame < ego_slots.frame + $future_frames
                then 'future'
        end as not_target_reason
    from ego_slots
    left join int_tracks_ordered
        on ego_slots.segment = int_tracks_ordered.segment
        and ego_slots.vehicle_id = int_tracks_ordered.vehicle_id
        and ego_slots.frame = int_tracks_ordered.frame_id
),

targets as (
    select
        slots_checked.* exclude (is_duplicate),
        slots_checked.not_target_reason is null as is_target
    from slots_checked
)

select * from targets
