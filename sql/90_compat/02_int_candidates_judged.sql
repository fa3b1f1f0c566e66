-- int_candidates_judged: the old name of int_stp_candidates_judged, kept as a view of it.
-- sql/README.md, Renamed relations, lists every old name.
-- one row per (segment, target_id, frame).
-- materialised as: view
-- task: stp
-- parameters: none
select * from int_stp_candidates_judged
