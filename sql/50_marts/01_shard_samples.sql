-- shard_samples: one row per sample with the arrays the Parquet shards hold (SPEC §5).
-- one row per (segment, target_id, frame).
-- Positions are relative to the target at t: subtracted in DOUBLE, cast to FLOAT once;
-- x is local_x (lateral), y is local_y (longitudinal); no rotation.
-- hist: [slot 0-8, step, xy] flattened in that (C) order, history frames
--   t - $history_frames, t - $history_frames + $history_step_frames, ..., t;
-- fut: [step, xy], the target at t + $future_step_frames, ..., t + $future_frames.
-- Empty slots are zeros in hist, slot_lane and slot_size, false in hist_mask.
-- The writer turns the lists into fixed-size lists of the widths these parameters give.
-- task: stp
-- parameters: $history_frames, $history_step_frames, $future_frames, $future_step_frames
with

int_samples as (
    select * from int_samples
),

int_slots as (
    select * from int_slots
),

int_tracks_ordered as (
    select * from int_tracks_ordered
),

sample_origins as (
    select
        int_samples.segment,
        int_samples.target_id,
        int_samples.frame,
        int_samples.lc_frame,
        int_samples.lc_direction,
        int_samples.split,
        int_samples.n_neighbours,
        int_tracks_ordered.local_x as origin_x,
        int_tracks_ordered.local_y as origin_y
    from int_samples
    inner join int_tracks_ordered
        on int_samples.segment = int_tracks_ordered.segment
        and int_samples.target_id = int_tracks_ordered.vehicle_id
        and int_samples.frame = int_tracks_ordered.frame_id
),

sample_slots as (
    select
        sample_origins.segment,
        sample_origins.target_id,
        sample_origins.frame,
        sample_origins.origin_x,
        sample_origins.origin_y,
        int_slots.slot,
        int_slots.slot_vehicle_id as vehicle_id
    from sample_origins
    inner join int_slots
        on sample_origins.segment = int_slots.segment
        and sample_origins.target_id = int_slots.vehicle_id
        and sample_origins.frame = int_slots.frame
),

slot_states as (
    select
        sample_slots.segment,
        sample_slots.target_id,
        sample_slots.frame,
        list(sample_slots.vehicle_id order by sample_slots.slot) as slot_ids,
        list(sample_slots.vehicle_id <> 0 order by sample_slots.slot) as hist_mask,
        list(
            coalesce(int_tracks_ordered.lane_id, 0)::tinyint order by sample_slots.slot
        ) as slot_lane,
        flatten(
            list(
                [
                    coalesce(int_tracks_ordered.v_length, 0)::float,
                    coalesce(int_tracks_ordered.v_width, 0)::float
                ]
                order by sample_slots.slot
            )
        ) as slot_size
    from sample_slots
    left join int_tracks_ordered
        on sample_slots.vehicle_id <> 0
        and sample_slots.segment = int_tracks_ordered.segment
        and sample_slots.vehicle_id = int_tracks_ordered.vehicle_id
        and sample_slots.frame = int_tracks_ordered.frame_id
    group by sample_slots.segment, sample_slots.target_id, sample_slots.frame
),

history_offsets as (
    select
        unnest(range(0, $history_frames + 1, $history_step_frames))::integer
            as offset_frames
),

history_points as (
    select
        sample_slots.segment,
        sample_slots.target_id,
        sample_slots.frame,
        sample_slots.slot,
        history_offsets.offset_frames,
        (int_tracks_ordered.local_x - sample_slots.origin_x)::float as dx_ft,
        (int_tracks_ordered.local_y - sample_slots.origin_y)::float as dy_ft
    from sample_slots
    cross join history_offsets
    left join int_tracks_ordered
        on sample_slots.vehicle_id <> 0
        and sample_slots.segment = int_tracks_ordered.segment
        and sample_slots.vehicle_id = int_tracks_ordered.vehicle_id
        and sample_slots.frame - $history_frames + history_offsets.offset_frames
            = int_tracks_ordered.frame_id
),

histories as (
    select
        history_points.segment,
        history_points.target_id,
        history_points.frame,
        flatten(
            list(
                [coalesce(history_points.dx_ft, 0), coalesce(history_points.dy_ft, 0)]
                order by history_points.slot, history_points.offset_frames
            )
        ) as hist
    from history_points
    group by history_points.segment, history_points.target_id, history_points.frame
),

future_offsets as (
    select
        unnest(
            range($future_step_frames, $future_frames + 1, $future_step_frames)
        )::integer as offset_frames
),

futures as (
    select
        sample_origins.segment,
        sample_origins.target_id,
        sample_origins.frame,
        flatten(
            list(
                [
                    (int_tracks_ordered.local_x - sample_origins.origin_x)::float,
                    (int_tracks_ordered.local_y - sample_origins.origin_y)::float
                ]
                order by future_offsets.offset_frames
            )
        ) as fut
    from sample_origins
    cross join future_offsets
    inner join int_tracks_ordered
        on sample_origins.segment = int_tracks_ordered.segment
        and sample_origins.target_id = int_tracks_ordered.vehicle_id
        and sample_origins.frame + future_offsets.offset_frames
            = int_tracks_ordered.frame_id
    group by sample_origins.segment, sample_origins.target_id, sample_origins.frame
),

shard_rows as (
    select
        ---------- keys
        sample_origins.segment,
        sample_origins.target_id,
        sample_origins.frame,
        sample_origins.lc_frame,
        sample_origins.lc_direction,
        sample_origins.split,
        ---------- slots
        slot_states.slot_ids,
        ---------- arrays, ft, relative to the target at t
        histories.hist,
        slot_states.hist_mask,
        futures.fut,
        ---------- for pictures
        [sample_origins.origin_x, sample_origins.origin_y] as origin,
        slot_states.slot_lane,
        slot_states.slot_size,
        sample_origins.n_neighbours::tinyint as n_neighbours
    from sample_origins
    inner join slot_states
        on sample_origins.segment = slot_states.segment
        and sample_origins.target_id = slot_states.target_id
        and sample_origins.frame = slot_states.frame
    inner join histories
        on sample_origins.segment = histories.segment
        and sample_origins.target_id = histories.target_id
        and sample_origins.frame = histories.frame
    inner join futures
        on sample_origins.segment = futures.segment
        and sample_origins.target_id = futures.target_id
        and sample_origins.frame = futures.frame
)

select * from shard_rows
order by shard_rows.segment, shard_rows.target_id, shard_rows.frame
