-- int_stp_sample_anchors: the samples of the STP build, by the vehicle each one is
-- about (its anchor: the STP target), for the split.
-- one row per (segment, anchor_id, frame).
-- task: stp
-- parameters: none
with

int_stp_candidates_judged as not materialized (
    select * from int_stp_candidates_judged
),

stp_samples as (
    select
        int_stp_candidates_judged.segment,
        int_stp_candidates_judged.target_id as anchor_id,
        int_stp_candidates_judged.frame
    from int_stp_candidates_judged
    where int_stp_candidates_judged.is_sample
)

select * from stp_samples
