-- int_cslstm_rows: every row of the protocol's recordings in single precision, with its
-- capped lane and its place in the vehicle's track (docs/cslstm.md §2).
-- one row per (ds_id, vehicle_id, frame).
-- local_x, local_y are FLOAT (stg_cslstm_tracks); lane is lane_id_raw capped at
-- $cslstm_lane_cap in $cslstm_lane_cap_locations.
-- row_index is 0-based within the track (rows ordered by frame); n_rows the track's length.
-- task: cslstm
-- parameters: $cslstm_lane_cap_locations, $cslstm_lane_cap, $cslstm_history_rows
with

stg_cslstm_tracks as not materialized (
    select * from stg_cslstm_tracks
),

rows_capped as (
    select
        stg_cslstm_tracks.ds_id,
        stg_cslstm_tracks.vehicle_id,
        stg_cslstm_tracks.frame,
        stg_cslstm_tracks.local_x,
        stg_cslstm_tracks.local_y,
        stg_cslstm_tracks.lane_id as lane_id_raw,
        case
            when list_contains($cslstm_lane_cap_locations, stg_cslstm_tracks.location)
                then least(stg_cslstm_tracks.lane_id, $cslstm_lane_cap)
            else stg_cslstm_tracks.lane_id
        end as lane
    from stg_cslstm_tracks
),

rows_placed as (
    select
        rows_capped.*,
        (row_number() over by_frame - 1)::integer as row_index,
        (count(*) over whole_track)::integer as n_rows,
        -- the frame of row $cslstm_history_rows (0-based); null on a shorter track
        nth_value(rows_capped.frame, $cslstm_history_rows + 1) over whole_track
            as history_frame,
        max(rows_capped.frame) over whole_track as last_frame
    from rows_capped
    window
        by_frame as (
            partition by rows_capped.ds_id, rows_capped.vehicle_id order by rows_capped.frame
        ),
        whole_track as (
            partition by rows_capped.ds_id, rows_capped.vehicle_id
            order by rows_capped.frame
            rows between unbounded preceding and unbounded following
        )
)

select * from rows_placed
