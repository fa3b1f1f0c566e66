-- int_mtp_sample_nodes: the nodes of every MTP sample (docs/mtp.md, Arrays), keyed by
-- the ego's row only (int_mtp_nodes adds the sample's segment, ego_id and frame).
-- one row per (ego_row, node); only present nodes; track_row the node vehicle's row at
-- t in int_mtp_track_rows; node_role 0 ego, 1 target, 2 surrounding.
-- Rows in (sample_row, node) order: a window of samples in shard order is a range of
-- rows, which the streamed shard query reads without scanning the rest.
-- node 0 the ego, 1-8 the targets at the ego's slot positions, 9 onwards the kept
-- surrounding vehicles in order of first appearance.
-- task: mtp
-- parameters: none
with

int_mtp_sample_anchors as not materialized (
    select * from int_mtp_sample_anchors
),

int_mtp_ego_slots as not materialized (
    select * from int_mtp_ego_slots
),

int_mtp_surrounding_ranked as not materialized (
    select * from int_mtp_surrounding_ranked
),

ego_nodes as (
    select
        int_mtp_sample_anchors.sample_row,
        int_mtp_sample_anchors.ego_row,
        0 as node,
        int_mtp_sample_anchors.anchor_id as vehicle_id,
        0::tinyint as node_role,
        int_mtp_sample_anchors.ego_row as track_row
    from int_mtp_sample_anchors
),

target_nodes as (
    select
        int_mtp_sample_anchors.sample_row,
        int_mtp_ego_slots.ego_row,
        int_mtp_ego_slots.target_position as node,
        int_mtp_ego_slots.vehicle_id,
        1::tinyint as node_role,
        int_mtp_ego_slots.target_row as track_row
    from int_mtp_ego_slots
    inner join int_mtp_sample_anchors
        on int_mtp_ego_slots.ego_row = int_mtp_sample_anchors.ego_row
    where int_mtp_ego_slots.is_target
),

surrounding_nodes as (
    select
        int_mtp_sample_anchors.sample_row,
        int_mtp_surrounding_ranked.ego_row,
        -- after the ego and the eight target positions
        (8 + int_mtp_surrounding_ranked.surrounding_rank)::integer as node,
        int_mtp_surrounding_ranked.vehicle_id,
        2::tinyint as node_role,
        int_mtp_surrounding_ranked.vehicle_row as track_row
    from int_mtp_surrounding_ranked
    inner join int_mtp_sample_anchors
        on int_mtp_surrounding_ranked.ego_row = int_mtp_sample_anchors.ego_row
    where int_mtp_surrounding_ranked.is_kept
),

nodes as (
    select * from ego_nodes
    union all
    select * from target_nodes
    union all
    select * from surrounding_nodes
)

select * from nodes
order by nodes.sample_row, nodes.node
