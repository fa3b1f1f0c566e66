-- stg_tracks: the ingested NGSIM rows in canonical columns and types.
-- one row per (segment, vehicle_id, frame_id); ingest already dropped duplicates
-- and resolved conflicting rows (docs/selection.md §1).
-- A view: ingest already wrote these types, so a copy would only cost time and disk.
-- materialised as: view
-- task: stp, mtp, cslstm
-- parameters: none
with

tracks as not materialized (
    select * from tracks
),

tracks_typed as (
    select
        ---------- ids
        tracks.segment::varchar as segment,
        tracks.location::varchar as location,
        tracks.vehicle_id::integer as vehicle_id,
        tracks.frame_id::integer as frame_id,
        tracks.total_frames::integer as total_frames,
        tracks.global_time::bigint as global_time,
        ---------- positions, ft
        tracks.local_x::double as local_x,
        tracks.local_y::double as local_y,
        tracks.global_x::double as global_x,
        tracks.global_y::double as global_y,
        ---------- vehicle
        tracks.v_length::double as v_length,
        tracks.v_width::double as v_width,
        tracks.v_class::integer as v_class,
        tracks.v_vel::double as v_vel,
        tracks.v_acc::double as v_acc,
        ---------- lane and neighbours
        tracks.lane_id::integer as lane_id,
        tracks.preceding::integer as preceding,
        tracks.following::integer as following,
        tracks.space_headway::double as space_headway,
        tracks.time_headway::double as time_headway
    from tracks
)

select * from tracks_typed
