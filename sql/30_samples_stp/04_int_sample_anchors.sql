-- int_sample_anchors: the samples of the STP build, by the vehicle each one is about (its
-- anchor), for the split: int_stp_sample_anchors under the one name every task gives the
-- relation that the split (40_split) reads.
-- one row per (segment, anchor_id, frame).
-- materialised as: view
-- task: stp
-- parameters: none
select * from int_stp_sample_anchors
