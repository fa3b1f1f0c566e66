-- int_cslstm_segments: the old name of stg_cslstm_segments, kept as a view of it.
-- sql/README.md, Renamed relations, lists every old name.
-- one row per segment.
-- materialised as: view
-- task: cslstm
-- parameters: none
select * from stg_cslstm_segments
