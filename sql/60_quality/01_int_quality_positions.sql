-- int_quality_positions: every row of the built segments with the positions the
-- plausibility checks read: local_y as ingested and, in a smoothed build, as smoothed.
-- one row per (segment, vehicle_id, frame_id).
-- local_y_smoothed is null unless the build smooths (int_smoothing_kernel.smoothing
-- 'sema'), when the rows come from int_tracks_smoothed, which carries both positions and
-- the ingested lanes, lengths and speeds (no join back). One row carries both positions
-- because the smoothing moves no row: the checks' pass along each vehicle then sorts the
-- rows once for both. segment_key (stg_segments') stands for the segment in the checks'
-- windows: integer keys sort three times faster than text.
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

segments_built as (
    select
        stg_segments.segment,
        stg_segments.segment_key
    from stg_segments
    where stg_segments.is_built
),

raw_rows as (
    select
        segments_built.segment_key,
        stg_tracks.segment,
        stg_tracks.vehicle_id,
        stg_tracks.frame_id,
        stg_tracks.lane_id,
        stg_tracks.local_y,
        null::double as local_y_smoothed,
        stg_tracks.v_length,
        stg_tracks.v_vel
    from stg_tracks
    inner join segments_built
        on stg_tracks.segment = segments_built.segment
    cross join int_smoothing_kernel
    where int_smoothing_kernel.smoothing <> 'sema'
),

smoothed_rows as (
    select
        segments_built.segment_key,
        int_tracks_smoothed.segment,
        int_tracks_smoothed.vehicle_id,
        int_tracks_smoothed.frame_id,
        int_tracks_smoothed.lane_id,
        int_tracks_smoothed.local_y_raw as local_y,
        int_tracks_smoothed.local_y as local_y_smoothed,
        int_tracks_smoothed.v_length,
        int_tracks_smoothed.v_vel
    from int_tracks_smoothed
    inner join segments_built
        on int_tracks_smoothed.segment = segments_built.segment
)

select * from raw_rows
union all
select * from smoothed_rows
