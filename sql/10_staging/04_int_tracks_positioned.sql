-- int_tracks_positioned: stg_tracks with the positions every task reads: the smoothed
-- ones of int_tracks_smoothed when the build smooths, else the raw ones.
-- one row per (segment, vehicle_id, frame_id), the columns of stg_tracks.
-- Only local_x and local_y change; lanes, lengths, speeds stay as ingested. A default
-- build's int_tracks_smoothed is empty, and this view its rows of stg_tracks as they are.
-- materialised as: view
-- task: stp, mtp, cslstm
-- parameters: none
with

stg_tracks as not materialized (
    select * from stg_tracks
),

int_tracks_smoothed as not materialized (
    select * from int_tracks_smoothed
),

tracks_positioned as (
    select
        stg_tracks.* replace (
            coalesce(int_tracks_smoothed.local_x, stg_tracks.local_x) as local_x,
            coalesce(int_tracks_smoothed.local_y, stg_tracks.local_y) as local_y
        )
    from stg_tracks
    left join int_tracks_smoothed
        on stg_tracks.segment = int_tracks_smoothed.segment
        and stg_tracks.vehicle_id = int_tracks_smoothed.vehicle_id
        and stg_tracks.frame_id = int_tracks_smoothed.frame_id
)

select * from tracks_positioned
