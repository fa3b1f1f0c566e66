-- int_mtp_nodes: the nodes of every MTP sample (docs/mtp.md, Arrays).
-- one row per (segment, ego_id, frame, node); only present nodes; track_row the node
-- vehicle's row at t and ego_row the ego's, in int_mtp_track_rows.
-- node 0 the ego, 1-8 the targets at the ego's slot positions, 9 onwards the kept
-- surrounding vehicles in order of first appearance.
-- task: mtp
-- inspected as: view
-- parameters: none
with

int_sample_anchors as not materialized (
    select * from int_sample_anchors
),

int_mtp_ego_slots as not materialized (
    select * from int_mtp_ego_slots
),

int_mtp_surrounding as not materialized (
    select * from int_mtp_surrounding
),

ego_nodes as (
    select
        int_sample_anchors.segment,
        int_sample_anchors.anchor_id as ego_id,
        int_sample_anchors.frame,
        0 as node,
        int_sample_anchors.anchor_id as vehicle_id,
        'ego' as role,
        int_sample_anchors.ego_row as track_row,
        int_sample_anchors.ego_row
    from int_sample_anchors
),

target_nodes as (
    select
        int_sample_anchors.segment,
        int_sample_anchors.anchor_id as ego_id,
        int_sample_anchors.frame,
        int_mtp_ego_slots.target_position as node,
        int_mtp_ego_slots.vehicle_id,
        'target' as role,
        int_mtp_ego_slots.target_row as track_row,
        int_mtp_ego_slots.ego_row
    from int_mtp_ego_slots
    inner join int_sample_anchors
        on int_mtp_ego_slots.ego_row = int_sample_anchors.ego_row
    where int_mtp_ego_slots.is_target
),

surrounding_nodes as (
    select
        int_mtp_surrounding.segment,
        int_mtp_surrounding.ego_id,
        int_mtp_surrounding.frame,
        -- after the ego and the eight target positions
        (8 + int_mtp_surrounding.surrounding_rank)::integer as node,
        int_mtp_surrounding.vehicle_id,
        'surrounding' as role,
        int_mtp_surrounding.vehicle_row as track_row,
        int_mtp_surrounding.ego_row
    from int_mtp_surrounding
    semi join int_sample_anchors
        on int_mtp_surrounding.ego_row = int_sample_anchors.ego_row
    where int_mtp_surrounding.is_kept
),

nodes as (
    select * from ego_nodes
    union all
    select * from target_nodes
    union all
    select * from surrounding_nodes
)

select * from nodes
