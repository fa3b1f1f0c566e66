-- stg_cslstm_tracks: the rows of the protocol's recordings, by ds_id, with positions in
-- single precision (docs/cslstm.md §2: the script casts the table to `single`); the positions
-- are int_tracks_positioned's (smoothed when the build smooths).
-- one row per (ds_id, vehicle_id, frame).
-- local_x, local_y are FLOAT (IEEE single, ft) from here on; lane_id is as recorded (the
-- protocol's lane cap is applied in int_cslstm_rows).
-- A view: int_cslstm_rows reads it once.
-- materialised as: view
-- task: cslstm
-- parameters: none
with

int_tracks_positioned as not materialized (
    select * from int_tracks_positioned
),

stg_cslstm_segments as not materialized (
    select * from stg_cslstm_segments
),

tracks_single as (
    select
        stg_cslstm_segments.ds_id,
        int_tracks_positioned.vehicle_id,
        int_tracks_positioned.frame_id as frame,
        int_tracks_positioned.local_x::float as local_x,
        int_tracks_positioned.local_y::float as local_y,
        int_tracks_positioned.lane_id,
        stg_cslstm_segments.location
    from int_tracks_positioned
    inner join stg_cslstm_segments
        on int_tracks_positioned.segment = stg_cslstm_segments.segment
        and stg_cslstm_segments.is_built
)

select * from tracks_single
