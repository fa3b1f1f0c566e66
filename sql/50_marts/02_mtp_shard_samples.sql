-- mtp_shard_samples: one row per MTP sample with the arrays its shards hold
-- (docs/mtp.md, Arrays), for the samples of segment $stream_segment with
-- $frame_from <= frame < $frame_to.
-- one row per (segment, ego_id, frame); rows ordered by (segment, frame, ego_id).
-- Streamed: the writer runs this file once per window of frames and writes each
-- window's rows straight to Parquet, so the paper's 667 k samples never sit in memory.
-- Positions are relative to the ego at t: subtracted in DOUBLE, cast to FLOAT once.
-- Nodes: 0 ego, 1-8 target positions, then $mtp_max_surrounding surrounding places.
-- task: mtp
-- streamed: stream_segment, frame_from, frame_to
-- parameters: $stream_segment, $frame_from, $frame_to, $mtp_max_surrounding,
--   $history_frames, $history_step_frames, $future_frames, $future_step_frames
with

int_mtp_samples as not materialized (
    select * from int_mtp_samples
),

int_mtp_nodes as not materialized (
    select * from int_mtp_nodes
),

int_slots as not materialized (
    select * from int_slots
),

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

int_mtp_track_windows as not materialized (
    select * from int_mtp_track_windows
),

window_samples as (
    select int_mtp_samples.*
    from int_mtp_samples
    where int_mtp_samples.segment = $stream_segment
        and int_mtp_samples.frame >= $frame_from
        and int_mtp_samples.frame < $frame_to
),

node_places as (
    -- the ego, the eight target positions, the surrounding places
    select unnest(range(0, 9 + $mtp_max_surrounding))::integer as node
),

sample_nodes as (
    select
        window_samples.segment,
        window_samples.ego_id,
        window_samples.frame,
        window_samples.origin_x,
        window_samples.origin_y,
        node_places.node,
        coalesce(int_mtp_nodes.vehicle_id, 0) as vehicle_id,
        case int_mtp_nodes.role
            when 'ego' then 0 when 'target' then 1 when 'surrounding' then 2 else -1
        end::tinyint as node_role
    from window_samples
    cross join node_places
    left join int_mtp_nodes
        on window_samples.segment = int_mtp_nodes.segment
        and window_samples.ego_id = int_mtp_nodes.ego_id
        and window_samples.frame = int_mtp_nodes.frame
        and node_places.node = int_mtp_nodes.node
),

node_states as (
    select
        sample_nodes.segment,
        sample_nodes.ego_id,
        sample_nodes.frame,
        list(sample_nodes.vehicle_id order by sample_nodes.node) as node_ids,
        list(sample_nodes.node_role order by sample_nodes.node) as node_role,
        list(sample_nodes.vehicle_id <> 0 order by sample_nodes.node) as hist_mask,
        list(
            coalesce(int_tracks_ordered.lane_id, 0)::tinyint order by sample_nodes.node
        ) as node_lane,
        flatten(
            list(
                [
                    coalesce(int_tracks_ordered.v_length, 0)::float,
                    coalesce(int_tracks_ordered.v_width, 0)::float
                ]
                order by sample_nodes.node
            )
        ) as node_size
    from sample_nodes
    left join int_tracks_ordered
        on sample_nodes.vehicle_id <> 0
        and sample_nodes.segment = int_tracks_ordered.segment
        and sample_nodes.vehicle_id = int_tracks_ordered.vehicle_id
        and sample_nodes.frame = int_tracks_ordered.frame_id
    group by all
),

node_windows as (
    -- each node's history (and a target's future) relative to the ego at t
    select
        sample_nodes.segment,
        sample_nodes.ego_id,
        sample_nodes.frame,
        sample_nodes.node,
        sample_nodes.node_role,
        coalesce(
            flatten(
                list_transform(
                    range(len(int_mtp_track_windows.hist_x)),
                    lambda i: [
                        (int_mtp_track_windows.hist_x[i + 1] - sample_nodes.origin_x)::float,
                        (int_mtp_track_windows.hist_y[i + 1] - sample_nodes.origin_y)::float
                    ]
                )
            ),
            [0::float for i in range(($history_frames // $history_step_frames + 1) * 2)]
        ) as node_hist,
        case
            when sample_nodes.node_role = 1
                then flatten(
                    list_transform(
                        range(len(int_mtp_track_windows.fut_x)),
                        lambda i: [
                            (int_mtp_track_windows.fut_x[i + 1] - sample_nodes.origin_x)
                            ::float,
                            (int_mtp_track_windows.fut_y[i + 1] - sample_nodes.origin_y)
                            ::float
                        ]
                    )
                )
            else [0::float for i in range($future_frames // $future_step_frames * 2)]
        end as node_fut
    from sample_nodes
    left join int_mtp_track_windows
        on sample_nodes.vehicle_id <> 0
        and sample_nodes.segment = int_mtp_track_windows.segment
        and sample_nodes.vehicle_id = int_mtp_track_windows.vehicle_id
        and sample_nodes.frame = int_mtp_track_windows.frame
),

histories as (
    select
        node_windows.segment,
        node_windows.ego_id,
        node_windows.frame,
        flatten(list(node_windows.node_hist order by node_windows.node)) as hist,
        flatten(
            list(node_windows.node_fut order by node_windows.node)
                filter (where node_windows.node between 1 and 8)
        ) as fut,
        list(node_windows.node_role = 1 order by node_windows.node)
            filter (where node_windows.node between 1 and 8) as fut_mask
    from node_windows
    group by all
),

centre_slots as (
    -- slots 1-8 of the ego and of each target position, as node indices of the sample
    select
        sample_nodes.segment,
        sample_nodes.ego_id,
        sample_nodes.frame,
        sample_nodes.node as centre,
        slot_numbers.slot,
        coalesce(slot_nodes.node, -1)::tinyint as slot_node
    from sample_nodes
    cross join (select unnest(range(1, 9))::integer as slot) as slot_numbers
    left join int_slots
        on sample_nodes.node_role in (0, 1)
        and sample_nodes.segment = int_slots.segment
        and sample_nodes.vehicle_id = int_slots.vehicle_id
        and sample_nodes.frame = int_slots.frame
        and slot_numbers.slot = int_slots.slot
    left join int_mtp_nodes as slot_nodes
        on int_slots.slot_vehicle_id <> 0
        and sample_nodes.segment = slot_nodes.segment
        and sample_nodes.ego_id = slot_nodes.ego_id
        and sample_nodes.frame = slot_nodes.frame
        and int_slots.slot_vehicle_id = slot_nodes.vehicle_id
    where sample_nodes.node <= 8
),

node_slot_lists as (
    select
        centre_slots.segment,
        centre_slots.ego_id,
        centre_slots.frame,
        list(centre_slots.slot_node order by centre_slots.centre, centre_slots.slot)
            as node_slots
    from centre_slots
    group by all
),

shard_rows as (
    select
        ---------- keys
        window_samples.segment,
        window_samples.ego_id,
        window_samples.frame,
        window_samples.split,
        ---------- nodes
        node_states.node_ids,
        node_states.node_role,
        ---------- arrays, ft, relative to the ego at t
        histories.hist,
        node_states.hist_mask,
        histories.fut,
        histories.fut_mask,
        node_slot_lists.node_slots,
        ---------- for pictures
        [window_samples.origin_x, window_samples.origin_y] as origin,
        node_states.node_lane,
        node_states.node_size,
        window_samples.n_targets::tinyint as n_targets,
        window_samples.n_surrounding::tinyint as n_surrounding,
        window_samples.surrounding_dropped::smallint as surrounding_dropped
    from window_samples
    inner join node_states
        on window_samples.segment = node_states.segment
        and window_samples.ego_id = node_states.ego_id
        and window_samples.frame = node_states.frame
    inner join histories
        on window_samples.segment = histories.segment
        and window_samples.ego_id = histories.ego_id
        and window_samples.frame = histories.frame
    inner join node_slot_lists
        on window_samples.segment = node_slot_lists.segment
        and window_samples.ego_id = node_slot_lists.ego_id
        and window_samples.frame = node_slot_lists.frame
)

select * from shard_rows
order by shard_rows.segment, shard_rows.frame, shard_rows.ego_id
