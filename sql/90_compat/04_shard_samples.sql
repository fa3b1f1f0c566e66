-- shard_samples: the old name of stp_shard_samples, kept as a view of it.
-- sql/README.md, Renamed relations, lists every old name.
-- one row per (segment, target_id, frame, slot).
-- materialised as: view
-- task: stp
-- parameters: none
select * from stp_shard_samples
