-- int_sample_anchors: the samples of the task being built, by the vehicle each one is
-- about (its anchor: the MTP ego), for the split.
-- one row per (segment, anchor_id, frame).
-- An ego frame is a sample when it has at least $mtp_min_targets targets.
-- task: mtp
-- parameters: $mtp_min_targets
with

int_mtp_targets as not materialized (
    select * from int_mtp_targets
),

ego_target_counts as (
    select
        int_mtp_targets.segment,
        int_mtp_targets.ego_id as anchor_id,
        int_mtp_targets.frame,
        count(*) filter (where int_mtp_targets.is_target) as n_targets
    from int_mtp_targets
    group by all
),

mtp_samples as (
    select
        ego_target_counts.segment,
        ego_target_counts.anchor_id,
        ego_target_counts.frame
    from ego_target_counts
    where ego_target_counts.n_targets >= $mtp_min_targets
)

select * from mtp_samples
