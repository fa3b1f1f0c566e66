-- int_mtp_samples: the MTP samples (docs/selection.md §4, docs/mtp.md) with their split and counts.
-- one row per (segment, ego_id, frame); ego_row the ego's row in int_mtp_track_rows,
-- sample_row its place in shard order (int_mtp_sample_anchors).
-- task: mtp
-- parameters: none
with

int_sample_splits as not materialized (
    select * from int_sample_splits
),

int_mtp_egos as not materialized (
    select * from int_mtp_egos
),

int_mtp_sample_anchors as not materialized (
    select * from int_mtp_sample_anchors
),

int_mtp_sample_nodes as not materialized (
    select * from int_mtp_sample_nodes
),

int_mtp_surrounding_ranked as not materialized (
    select * from int_mtp_surrounding_ranked
),

node_counts as (
    select
        int_mtp_sample_nodes.ego_row,
        count(*) filter (where int_mtp_sample_nodes.node_role = 1) as n_targets,
        count(*) filter (where int_mtp_sample_nodes.node_role = 2) as n_surrounding
    from int_mtp_sample_nodes
    group by int_mtp_sample_nodes.ego_row
),

dropped_counts as (
    select
        int_mtp_surrounding_ranked.ego_row,
        count(*) as surrounding_dropped
    from int_mtp_surrounding_ranked
    where not int_mtp_surrounding_ranked.is_kept
    group by int_mtp_surrounding_ranked.ego_row
),

samples as (
    select
        int_sample_splits.segment,
        int_sample_splits.anchor_id as ego_id,
        int_sample_splits.frame,
        int_sample_splits.split,
        int_mtp_egos.origin_x,
        int_mtp_egos.origin_y,
        node_counts.n_targets,
        node_counts.n_surrounding,
        coalesce(dropped_counts.surrounding_dropped, 0) as surrounding_dropped,
        int_mtp_egos.ego_row,
        int_mtp_sample_anchors.sample_row
    from int_sample_splits
    inner join int_mtp_egos
        on int_sample_splits.segment = int_mtp_egos.segment
        and int_sample_splits.anchor_id = int_mtp_egos.ego_id
        and int_sample_splits.frame = int_mtp_egos.frame
    inner join int_mtp_sample_anchors
        on int_mtp_egos.ego_row = int_mtp_sample_anchors.ego_row
    inner join node_counts
        on int_mtp_egos.ego_row = node_counts.ego_row
    left join dropped_counts
        on int_mtp_egos.ego_row = dropped_counts.ego_row
)

select * from samples
