-- shard_samples: one row per sample with the arrays the Parquet shards hold (SPEC §5).
-- one row per (segment, target_id, frame).
-- Positions are relative to the target at t: subtracted in DOUBLE, cast to FLOAT once;
-- x is local_x (lateral), y is local_y (longitudinal); no rotation.
-- hist: [slot 0-8, step, xy] flattened in that (C) order, history frames
--   t - $history_frames, t - $history_frames + $history_step_frames, ..., t;
-- fut: [step, xy], the target at t + $future_step_frames, ..., t + $future_frames.
-- Empty slots are zeros in hist, slot_lane and slot_size, false in hist_mask.
-- The writer turns the lists into fixed-size lists of the widths these parameters give.
-- Arrays come from one list per run of frames of the vehicles that a sample needs
-- (the history, and the target's future, lie in the run that holds t), indexed by
-- frame: no join per history point, no sort per point.
-- task: stp
-- parameters: $history_frames, $history_step_frames, $future_frames, $future_step_frames
with

int_samples as not materialized (
    select * from int_samples
),

int_slots as not materialized (
    select * from int_slots
),

int_tracks_ordered as not materialized (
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

vehicle_frames as (
    -- every (vehicle, t) some sample reads, with its row at t: a sample's non-empty
    -- slots all have a row at t and every frame of their history (int_candidates_judged)
    select
        int_tracks_ordered.segment,
        int_tracks_ordered.vehicle_id,
        int_tracks_ordered.frame_id as frame,
        int_tracks_ordered.run_start_frame,
        int_tracks_ordered.lane_id,
        int_tracks_ordered.v_length,
        int_tracks_ordered.v_width
    from int_tracks_ordered
    semi join sample_slots
        on sample_slots.vehicle_id <> 0
        and int_tracks_ordered.segment = sample_slots.segment
        and int_tracks_ordered.vehicle_id = sample_slots.vehicle_id
        and int_tracks_ordered.frame_id = sample_slots.frame
),

run_frames as (
    -- the frames read in each run, run by run
    select
        vehicle_frames.segment,
        vehicle_frames.vehicle_id,
        vehicle_frames.run_start_frame,
        list(vehicle_frames.frame) as frames
    from vehicle_frames
    group by all
),

run_tracks as (
    -- a run's positions as lists: element i is frame run_start_frame + i
    select
        int_tracks_ordered.segment,
        int_tracks_ordered.vehicle_id,
        int_tracks_ordered.run_start_frame,
        list(int_tracks_ordered.local_x order by int_tracks_ordered.frame_id) as run_x,
        list(int_tracks_ordered.local_y order by int_tracks_ordered.frame_id) as run_y
    from int_tracks_ordered
    semi join run_frames
        on int_tracks_ordered.segment = run_frames.segment
        and int_tracks_ordered.vehicle_id = run_frames.vehicle_id
        and int_tracks_ordered.run_start_frame = run_frames.run_start_frame
    group by all
),

vehicle_windows as (
    -- the absolute history (and future) positions of every (vehicle, t) read
    select
        run_frames.segment,
        run_frames.vehicle_id,
        unnest(
            list_transform(
                run_frames.frames,
                lambda t: {
                    'frame': t,
                    'hist_x': list_transform(
                        range(t - $history_frames, t + 1, $history_step_frames),
                        lambda f: run_tracks.run_x[f - run_frames.run_start_frame + 1]
                    ),
                    'hist_y': list_transform(
                        range(t - $history_frames, t + 1, $history_step_frames),
                        lambda f: run_tracks.run_y[f - run_frames.run_start_frame + 1]
                    ),
                    'fut_x': list_transform(
                        range(t + $future_step_frames, t + $future_frames + 1, $future_step_frames),
                        lambda f: run_tracks.run_x[f - run_frames.run_start_frame + 1]
                    ),
                    'fut_y': list_transform(
                        range(t + $future_step_frames, t + $future_frames + 1, $future_step_frames),
                        lambda f: run_tracks.run_y[f - run_frames.run_start_frame + 1]
                    )
                }
            ),
            recursive := true
        )
    from run_frames
    inner join run_tracks
        on run_frames.segment = run_tracks.segment
        and run_frames.vehicle_id = run_tracks.vehicle_id
        and run_frames.run_start_frame = run_tracks.run_start_frame
),

slot_arrays as (
    -- one slot of one sample: its history relative to the target at t, zeros if empty
    select
        sample_slots.segment,
        sample_slots.target_id,
        sample_slots.frame,
        sample_slots.slot,
        sample_slots.vehicle_id,
        coalesce(vehicle_frames.lane_id, 0)::tinyint as lane_id,
        coalesce(vehicle_frames.v_length, 0)::float as v_length,
        coalesce(vehicle_frames.v_width, 0)::float as v_width,
        case
            when sample_slots.vehicle_id = 0
                then [0::float for i in range(($history_frames // $history_step_frames + 1) * 2)]
            else flatten(
                list_transform(
                    list_zip(vehicle_windows.hist_x, vehicle_windows.hist_y),
                    lambda p: [
                        (p[1] - sample_slots.origin_x)::float,
                        (p[2] - sample_slots.origin_y)::float
                    ]
                )
            )
        end as slot_hist,
        case
            when sample_slots.slot = 0
                then flatten(
                    list_transform(
                        list_zip(vehicle_windows.fut_x, vehicle_windows.fut_y),
                        lambda p: [
                            (p[1] - sample_slots.origin_x)::float,
                            (p[2] - sample_slots.origin_y)::float
                        ]
                    )
                )
        end as slot_fut
    from sample_slots
    left join vehicle_frames
        on sample_slots.vehicle_id <> 0
        and sample_slots.segment = vehicle_frames.segment
        and sample_slots.vehicle_id = vehicle_frames.vehicle_id
        and sample_slots.frame = vehicle_frames.frame
    left join vehicle_windows
        on sample_slots.vehicle_id <> 0
        and sample_slots.segment = vehicle_windows.segment
        and sample_slots.vehicle_id = vehicle_windows.vehicle_id
        and sample_slots.frame = vehicle_windows.frame
),

sample_arrays as (
    select
        slot_arrays.segment,
        slot_arrays.target_id,
        slot_arrays.frame,
        list(slot_arrays.vehicle_id order by slot_arrays.slot) as slot_ids,
        flatten(list(slot_arrays.slot_hist order by slot_arrays.slot)) as hist,
        list(slot_arrays.vehicle_id <> 0 order by slot_arrays.slot) as hist_mask,
        any_value(slot_arrays.slot_fut) filter (where slot_arrays.slot = 0) as fut,
        list(slot_arrays.lane_id order by slot_arrays.slot) as slot_lane,
        flatten(
            list([slot_arrays.v_length, slot_arrays.v_width] order by slot_arrays.slot)
        ) as slot_size
    from slot_arrays
    group by slot_arrays.segment, slot_arrays.target_id, slot_arrays.frame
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
        sample_arrays.slot_ids,
        ---------- arrays, ft, relative to the target at t
        sample_arrays.hist,
        sample_arrays.hist_mask,
        sample_arrays.fut,
        ---------- for pictures
        [sample_origins.origin_x, sample_origins.origin_y] as origin,
        sample_arrays.slot_lane,
        sample_arrays.slot_size,
        sample_origins.n_neighbours::tinyint as n_neighbours
    from sample_origins
    inner join sample_arrays
        on sample_origins.segment = sample_arrays.segment
        and sample_origins.target_id = sample_arrays.target_id
        and sample_origins.frame = sample_arrays.frame
)

select * from shard_rows
order by shard_rows.segment, shard_rows.target_id, shard_rows.frame
