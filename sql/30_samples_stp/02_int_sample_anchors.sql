-- int_sample_anchors: the samples of the task being built, by the vehicle each one is
-- about (its anchor: the STP target), for the split.
-- one row per (segment, anchor_id, frame).
-- task: stp
-- parameters: none
with

int_candidates_judged as not materialized (
    select * from int_candidates_judged
),

stp_samples as (
    select
        int_candidates_judged.segment,
        int_candidates_judged.target_id as anchor_id,
        int_candidates_judged.frame
    from int_candidates_judged
    where int_candidates_judged.is_sample
)

select * from stp_samples
