-- int_mtp_surrounding: the surrounding vehicles of every ego frame (docs/mtp.md, 4):
-- int_mtp_surrounding_ranked with the sample's keys.
-- one row per (segment, ego_id, frame, vehicle_id); ego_row and vehicle_row (the
-- vehicle's row at t) in int_mtp_track_rows.
-- Numbered by first appearance (target position, then slot); is_kept: within the cap.
-- task: mtp
-- materialised as: view
-- parameters: none
with

int_mtp_egos as not materialized (
    select * from int_mtp_egos
),

int_mtp_surrounding_ranked as not materialized (
    select * from int_mtp_surrounding_ranked
),

surrounding as (
    select
        int_mtp_egos.segment,
        int_mtp_egos.ego_id,
        int_mtp_egos.frame,
        int_mtp_surrounding_ranked.vehicle_id,
        int_mtp_surrounding_ranked.surrounding_rank,
        int_mtp_surrounding_ranked.is_kept,
        int_mtp_surrounding_ranked.ego_row,
        int_mtp_surrounding_ranked.vehicle_row
    from int_mtp_surrounding_ranked
    inner join int_mtp_egos
        on int_mtp_surrounding_ranked.ego_row = int_mtp_egos.ego_row
)

select * from surrounding
