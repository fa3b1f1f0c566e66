-- int_quality_positions: every row of the built segments with the positions the
-- plausibility checks read: as ingested ('raw') and, in a smoothed build, as smoothed.
-- one row per (positions, segment, vehicle_id, frame_id); positions 'raw' or 'smoothed'.
-- positions_key (0 raw, 1 smoothed) and segment_key (the segment's place in name order)
-- stand for them in the checks' windows: integer keys sort three times faster than text.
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

segments_numbered as (
    select
        stg_segments.segment,
        row_number() over (order by stg_segments.segment)::integer as segment_key
    from stg_segments
    where stg_segments.is_built
),

raw_rows as (
    select
        'raw' as positions,
        0 as positions_key,
        segments_numbered.segment_key,
        stg_tracks.segment,
        stg_tracks.vehicle_id,
        stg_tracks.frame_id,
        stg_tracks.lane_id,
        stg_tracks.local_y,
        stg_tracks.v_length,
        stg_tracks.v_vel
    from stg_tracks
    inner join segments_numbered
        on stg_tracks.segment = segments_numbered.segment
),

smoothed_rows as (
    -- int_tracks_smoothed carries the ingested lanes, lengths and speeds: no join back
    select
        'smoothed' as positions,
        1 as positions_key,
        segments_numbered.segment_key,
        int_tracks_smoothed.segment,
        int_tracks_smoothed.vehicle_id,
        int_tracks_smoothed.frame_id,
        int_tracks_smoothed.lane_id,
        int_tracks_smoothed.local_y,
        int_tracks_smoothed.v_length,
        int_tracks_smoothed.v_vel
    from int_tracks_smoothed
    inner join segments_numbered
        on int_tracks_smoothed.segment = segments_numbered.segment
)

select * from raw_rows
union all
select * from smoothed_rows
