-- int_mtp_nodes: the nodes of every MTP sample (docs/mtp.md, Arrays):
-- int_mtp_sample_nodes with the sample's keys.
-- one row per (segment, ego_id, frame, node); only present nodes; track_row the node
-- vehicle's row at t and ego_row the ego's, in int_mtp_track_rows.
-- node 0 the ego, 1-8 the targets at the ego's slot positions, 9 onwards the kept
-- surrounding vehicles in order of first appearance.
-- task: mtp
-- materialised as: view
-- parameters: none
with

int_mtp_egos as not materialized (
    select * from int_mtp_egos
),

int_mtp_sample_nodes as not materialized (
    select * from int_mtp_sample_nodes
),

nodes as (
    select
        int_mtp_egos.segment,
        int_mtp_egos.ego_id,
        int_mtp_egos.frame,
        int_mtp_sample_nodes.node,
        int_mtp_sample_nodes.vehicle_id,
        case int_mtp_sample_nodes.node_role
            when 0 then 'ego' when 1 then 'target' when 2 then 'surrounding'
        end as role,
        int_mtp_sample_nodes.track_row,
        int_mtp_sample_nodes.ego_row
    from int_mtp_sample_nodes
    inner join int_mtp_egos
        on int_mtp_sample_nodes.ego_row = int_mtp_egos.ego_row
)

select * from nodes
