-- mtp_shard_nodes: the present nodes of the MTP samples of segment $stream_segment
-- with $frame_from <= frame < $frame_to, each with its row in int_mtp_track_rows
-- (docs/mtp.md, Arrays), from which the shard writer gathers the sample's arrays.
-- one row per (segment, ego_id, frame, node); rows ordered by (sample_row, node), that
-- is (frame, ego_id, node): a sample's rows are consecutive and begin with its ego.
-- Streamed: the writer runs this file once per window of frames and writes each
-- window's samples straight to Parquet, so the paper's 667 k samples never sit in memory.
-- The writer takes a node's history from the rows track_row - $history_frames ..
-- track_row (every $history_step_frames-th), a target's future from the rows
-- track_row + $future_step_frames .. track_row + $future_frames (int_mtp_track_rows
-- says why rows are frames), positions relative to the ego at t subtracted in DOUBLE
-- and cast to FLOAT once; and each centre's slots (the ego's and every target's
-- slots 1-8 at t in int_mtp_row_slots) as the node holding that vehicle, -1 if none.
-- task: mtp
-- streamed: stream_segment, frame_from, frame_to
-- parameters: $stream_segment, $frame_from, $frame_to
with

int_mtp_samples as not materialized (
    select * from int_mtp_samples
),

int_mtp_sample_nodes as not materialized (
    select * from int_mtp_sample_nodes
),

window_samples as (
    select int_mtp_samples.*
    from int_mtp_samples
    where int_mtp_samples.segment = $stream_segment
        and int_mtp_samples.frame >= $frame_from
        and int_mtp_samples.frame < $frame_to
),

shard_nodes as (
    select
        ---------- the sample
        window_samples.segment,
        window_samples.ego_id,
        window_samples.frame,
        window_samples.split,
        window_samples.origin_x,
        window_samples.origin_y,
        window_samples.n_targets::tinyint as n_targets,
        window_samples.n_surrounding::tinyint as n_surrounding,
        window_samples.surrounding_dropped::smallint as surrounding_dropped,
        ---------- the node
        int_mtp_sample_nodes.node,
        int_mtp_sample_nodes.vehicle_id,
        int_mtp_sample_nodes.node_role,
        int_mtp_sample_nodes.track_row,
        int_mtp_sample_nodes.sample_row
    from int_mtp_sample_nodes
    inner join window_samples
        on int_mtp_sample_nodes.sample_row = window_samples.sample_row
)

select * from shard_nodes
order by shard_nodes.sample_row, shard_nodes.node
