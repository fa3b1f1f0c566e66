-- int_mtp_sample_anchors: the samples of the MTP build, by the vehicle each one is
-- about (its anchor: the MTP ego), for the split.
-- one row per (segment, anchor_id, frame); ego_row its row in int_mtp_track_rows;
-- sample_row = 0, 1, 2, ... in shard order (segment, frame, anchor_id).
-- An ego frame is a sample when it has at least $mtp_min_targets targets.
-- task: mtp
-- parameters: $mtp_min_targets
with

int_mtp_egos as not materialized (
    select * from int_mtp_egos
),

int_mtp_ego_slots as not materialized (
    select * from int_mtp_ego_slots
),

ego_target_counts as (
    select
        int_mtp_ego_slots.ego_row,
        count(*) filter (where int_mtp_ego_slots.is_target) as n_targets
    from int_mtp_ego_slots
    group by int_mtp_ego_slots.ego_row
),

mtp_samples as (
    select
        int_mtp_egos.segment,
        int_mtp_egos.ego_id as anchor_id,
        int_mtp_egos.frame,
        int_mtp_egos.ego_row,
        (
            row_number() over (
                order by int_mtp_egos.segment, int_mtp_egos.frame, int_mtp_egos.ego_id
            ) - 1
        )::integer as sample_row
    from ego_target_counts
    inner join int_mtp_egos
        on ego_target_counts.ego_row = int_mtp_egos.ego_row
    where ego_target_counts.n_targets >= $mtp_min_targets
)

select * from mtp_samples
