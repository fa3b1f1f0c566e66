-- int_sample_anchors: the samples of the MTP build, by the vehicle each one is about (its
-- anchor), for the split: int_mtp_sample_anchors under the one name every task gives the
-- relation that the split (40_split) reads.
-- one row per (segment, anchor_id, frame); ego_row and sample_row as in
-- int_mtp_sample_anchors (the split reads only the key).
-- materialised as: view
-- task: mtp
-- parameters: none
select * from int_mtp_sample_anchors
