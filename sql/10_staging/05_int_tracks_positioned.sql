-- int_tracks_positioned: the rows of the built segments with the columns every task
-- reads, and the positions it reads: the smoothed ones of int_tracks_smoothed when the
-- build smooths (int_smoothing_kernel.smoothing 'sema'), else the raw ones of stg_tracks.
-- one row per (segment, vehicle_id, frame_id): segment, vehicle_id, frame_id, local_x,
-- local_y, v_length, v_width, lane_id, preceding, following.
-- Only local_x and local_y change; lanes, lengths and neighbours stay as ingested. Either
-- source alone, never a join of the two: int_tracks_smoothed carries these columns, and a
-- default build reads stg_tracks' rows as they are.
-- materialised as: view
-- task: stp, mtp, cslstm
-- parameters: none
with

stg_tracks as not materialized (
    select * from stg_tracks
),

stg_segments as not materialized (
    select * from stg_segments
),

int_smoothing_kernel as not materialized (
    select * from int_smoothing_kernel
),

int_tracks_smoothed as not materialized (
    select * from int_tracks_smoothed
),

raw_rows as (
    select
        stg_tracks.segment,
        stg_tracks.vehicle_id,
        stg_tracks.frame_id,
        stg_tracks.local_x,
        stg_tracks.local_y,
        stg_tracks.v_length,
        stg_tracks.v_width,
        stg_tracks.lane_id,
        stg_tracks.preceding,
        stg_tracks.following
    from stg_tracks
    semi join stg_segments
        on stg_tracks.segment = stg_segments.segment
        and stg_segments.is_built
    cross join int_smoothing_kernel
    where int_smoothing_kernel.smoothing <> 'sema'
),

smoothed_rows as (
    select
        int_tracks_smoothed.segment,
        int_tracks_smoothed.vehicle_id,
        int_tracks_smoothed.frame_id,
        int_tracks_smoothed.local_x,
        int_tracks_smoothed.local_y,
        int_tracks_smoothed.v_length,
        int_tracks_smoothed.v_width,
        int_tracks_smoothed.lane_id,
        int_tracks_smoothed.preceding,
        int_tracks_smoothed.following
    from int_tracks_smoothed
)

select * from raw_rows
union all
select * from smoothed_rows
