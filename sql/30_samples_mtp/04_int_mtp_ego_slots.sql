-- int_mtp_ego_slots: the ego's slots 1-8 at t and which of them are targets
-- (docs/mtp.md, 2), keyed by the ego's row only (int_mtp_targets adds the sample's
-- segment, ego_id and frame): the relations after it join on ego_row.
-- one row per (ego_row, target_position), positions 1-8; target_row the slot
-- vehicle's row at t in int_mtp_track_rows.
-- A slot's vehicle is a target when it has every frame t - h .. t and t + 1 .. t + f
-- (int_mtp_row_slots), and it is not already in a lower slot of the ego.
-- The ego itself (in a neighbour's slot of its own slots) is never its own target.
-- not_target_reason says why not: empty, ego, duplicate, no_row_at_t, history, future.
-- task: mtp
-- inspected as: view
-- parameters: none
with

int_mtp_egos as not materialized (
    select * from int_mtp_egos
),

int_mtp_row_slots as not materialized (
    select * from int_mtp_row_slots
),

ego_slots as (
    select
        int_mtp_egos.ego_id,
        int_mtp_egos.ego_row,
        int_mtp_row_slots.slot as target_position,
        int_mtp_row_slots.slot_vehicle_id as vehicle_id,
        int_mtp_row_slots.slot_row,
        int_mtp_row_slots.slot_has_history,
        int_mtp_row_slots.slot_has_future,
        int_mtp_row_slots.slot_vehicle_id <> 0
        and int_mtp_row_slots.slot > min(int_mtp_row_slots.slot) over (
            partition by int_mtp_egos.ego_row, int_mtp_row_slots.slot_vehicle_id
        ) as is_duplicate
    from int_mtp_egos
    inner join int_mtp_row_slots
        on int_mtp_egos.ego_row = int_mtp_row_slots.track_row
),

slots_checked as (
    select
        ego_slots.*,
        case
            when ego_slots.vehicle_id = 0 then 'empty'
            when ego_slots.vehicle_id = ego_slots.ego_id then 'ego'
            when ego_slots.is_duplicate then 'duplicate'
            when ego_slots.slot_row is null then 'no_row_at_t'
            when not ego_slots.slot_has_history then 'history'
            when not ego_slots.slot_has_future then 'future'
        end as not_target_reason
    from ego_slots
),

ego_slots_judged as (
    select
        slots_checked.ego_row,
        slots_checked.target_position,
        slots_checked.vehicle_id,
        slots_checked.not_target_reason,
        slots_checked.not_target_reason is null as is_target,
        slots_checked.slot_row as target_row
    from slots_checked
)

select * from ego_slots_judged
