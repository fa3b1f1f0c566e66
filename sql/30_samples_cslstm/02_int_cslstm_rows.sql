-- int_cslstm_rows: every row of the protocol's recordings in single precision, with its
-- capped lane and its place in the vehicle's track (protocol §2).
-- one row per (ds_id, vehicle_id, frame).
-- x, y are FLOAT (IEEE single) from here on, as the script casts the table to `single`.
-- row_index is 0-based within the track (rows ordered by frame); n_rows the track's length.
-- task: cslstm
-- parameters: $cslstm_lane_cap_locations, $cslstm_lane_cap, $cslstm_history_rows
with

stg_tracks as not materialized (
    select * from int_tracks_positioned
),

int_cslstm_segments as (
    select * from int_cslstm_segments
),

rows_single as (
    select
        int_cslstm_segments.ds_id,
        stg_tracks.vehicle_id,
        stg_tracks.frame_id as frame,
        stg_tracks.local_x::float as x,
        stg_tracks.local_y::float as y,
        stg_tracks.lane_id as lane_id_raw,
        case
            when list_contains($cslstm_lane_cap_locations, int_cslstm_segments.location)
                then least(stg_tracks.lane_id, $cslstm_lane_cap)
            else stg_tracks.lane_id
        end as lane
    from stg_tracks
    inner join int_cslstm_segments
        on stg_tracks.segment = int_cslstm_segments.segment
        and int_cslstm_segments.is_built
),

rows_placed as (
    select
        rows_single.*,
        (row_number() over by_frame - 1)::integer as row_index,
        (count(*) over whole_track)::integer as n_rows,
        -- the frame of row $cslstm_history_rows (0-based); null on a shorter track
        nth_value(rows_single.frame, $cslstm_history_rows + 1) over whole_track
            as history_frame,
        max(rows_single.frame) over whole_track as last_frame
    from rows_single
    window
        by_frame as (
            partition by rows_single.ds_id, rows_single.vehicle_id order by rows_single.frame
        ),
        whole_track as (
            partition by rows_single.ds_id, rows_single.vehicle_id
            order by rows_single.frame
            rows between unbounded preceding and unbounded following
        )
)

select * from rows_placed
