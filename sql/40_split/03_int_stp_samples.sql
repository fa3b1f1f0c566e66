-- int_stp_samples: the STP samples (docs/selection.md §3) with their split.
-- one row per (segment, target_id, frame).
-- task: stp
-- parameters: none
with

int_stp_candidates_judged as not materialized (
    select * from int_stp_candidates_judged
),

int_sample_splits as not materialized (
    select * from int_sample_splits
),

samples as (
    select
        int_stp_candidates_judged.* exclude (is_sample, reject_reason),
        int_sample_splits.split
    from int_stp_candidates_judged
    inner join int_sample_splits
        on int_stp_candidates_judged.segment = int_sample_splits.segment
        and int_stp_candidates_judged.target_id = int_sample_splits.anchor_id
        and int_stp_candidates_judged.frame = int_sample_splits.frame
)

select * from samples
