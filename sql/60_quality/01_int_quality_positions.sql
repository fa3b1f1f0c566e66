-- int_quality_positions: every row of the built segments with the positions the
-- plausibility checks read: as ingested ('raw') and, in a smoothed build, as smoothed.
-- one row per (positions, segment, vehicle_id, frame_id); positions 'raw' or 'smoothed'.
-- The 'smoothed' rows exist only when int_tracks_smoothed has rows ($smoothing sema);
-- lanes, lengths and speeds are the ingested ones in both.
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

int_tracks_smoothed as not materialized (
    select * from int_tracks_smoothed
),

raw_rows as (
    select
        'raw' as positions,
        stg_tracks.segment,
        stg_tracks.vehicle_id,
        stg_tracks.frame_id,
        stg_tracks.lane_id,
        stg_tracks.local_y,
        stg_tracks.v_length,
        stg_tracks.v_vel
    from stg_tracks
    semi join stg_segments
        on stg_tracks.segment = stg_segments.segment
        and stg_segments.is_built
),

smoothed_rows as (
    select
        'smoothed' as positions,
        stg_tracks.segment,
        stg_tracks.vehicle_id,
        stg_tracks.frame_id,
        stg_tracks.lane_id,
        int_tracks_smoothed.local_y,
        stg_tracks.v_length,
        stg_tracks.v_vel
    from int_tracks_smoothed
    inner join stg_tracks
        on int_tracks_smoothed.segment = stg_tracks.segment
        and int_tracks_smoothed.vehicle_id = stg_tracks.vehicle_id
        and int_tracks_smoothed.frame_id = stg_tracks.frame_id
)

select * from raw_rows
union all
select * from smoothed_rows
