-- int_mtp_targets: the ego's slots 1-8 at t and which of them are targets
-- (docs/mtp.md, 2): int_mtp_ego_slots with the sample's keys.
-- one row per (segment, ego_id, frame, target_position), positions 1-8; ego_row and
-- target_row (the slot vehicle's row at t) in int_mtp_track_rows.
-- not_target_reason says why a slot is no target: empty, ego, duplicate, no_row_at_t,
-- history, future.
-- task: mtp
-- materialised as: view
-- parameters: none
with

int_mtp_egos as not materialized (
    select * from int_mtp_egos
),

int_mtp_ego_slots as not materialized (
    select * from int_mtp_ego_slots
),

targets as (
    select
        int_mtp_egos.segment,
        int_mtp_egos.ego_id,
        int_mtp_egos.frame,
        int_mtp_ego_slots.target_position,
        int_mtp_ego_slots.vehicle_id,
        int_mtp_ego_slots.not_target_reason,
        int_mtp_ego_slots.is_target,
        int_mtp_ego_slots.ego_row,
        int_mtp_ego_slots.target_row
    from int_mtp_ego_slots
    inner join int_mtp_egos
        on int_mtp_ego_slots.ego_row = int_mtp_egos.ego_row
)

select * from targets
