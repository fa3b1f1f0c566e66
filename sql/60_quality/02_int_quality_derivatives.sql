-- int_quality_derivatives: every row the checks read, with its place in its run, the
-- lane of the run's previous row and, on interior rows, the position-derived speed and
-- acceleration of both positions (dt = 0.1 s, the NGSIM frame rate; y = local_y, ft).
-- one row per (segment, vehicle_id, frame_id).
-- A run is a maximal stretch of consecutive frames of one vehicle; a row is interior
-- when its run has the frames just before and after it. On interior rows
--   speed_fps = (y[f+1] - y[f-1]) / (2 dt),  accel_fps2 = (y[f+1] - 2 y[f] + y[f-1]) / dt^2
-- and null elsewhere; speed_fps_smoothed and accel_fps2_smoothed the same of the smoothed
-- positions (null unless the build smooths: has_smoothed). previous_lane_id is null on a
-- run's first row. Runs, lanes and v_vel are the same for both positions (smoothing moves
-- no row and changes no lane), so one pass along each vehicle serves both; it is written
-- twice, once for each kind of build, so that a default build sorts no smoothed column.
-- A view: int_quality_checks reads it once (on integer keys; the text columns it does not
-- read are never carried through the sort); int_quality_rows gives it one row per kind of
-- positions.
-- materialised as: view
-- task: stp, mtp, cslstm
-- parameters: none
with

int_quality_positions as not materialized (
    select * from int_quality_positions
),

rows_raw_only as (
    -- a default build's rows: the raw positions alone, so that it sorts no smoothed column
    select
        int_quality_positions.*,
        lag(int_quality_positions.frame_id) over by_frame as previous_frame_id,
        lead(int_quality_positions.frame_id) over by_frame as next_frame_id,
        lag(int_quality_positions.local_y) over by_frame as previous_local_y,
        lead(int_quality_positions.local_y) over by_frame as next_local_y,
        null::double as previous_local_y_smoothed,
        null::double as next_local_y_smoothed,
        lag(int_quality_positions.lane_id) over by_frame as lag_lane_id,
        -- constant within a run of consecutive frames (gaps-and-islands)
        int_quality_positions.frame_id - row_number() over by_frame as run_key
    from int_quality_positions
    where int_quality_positions.local_y_smoothed is null
    window by_frame as (
        partition by int_quality_positions.segment_key, int_quality_positions.vehicle_id
        order by int_quality_positions.frame_id
    )
),

rows_both as (
    -- a smoothed build's rows: both positions in the same pass
    select
        int_quality_positions.*,
        lag(int_quality_positions.frame_id) over by_frame as previous_frame_id,
        lead(int_quality_positions.frame_id) over by_frame as next_frame_id,
        lag(int_quality_positions.local_y) over by_frame as previous_local_y,
        lead(int_quality_positions.local_y) over by_frame as next_local_y,
        lag(int_quality_positions.local_y_smoothed) over by_frame
            as previous_local_y_smoothed,
        lead(int_quality_positions.local_y_smoothed) over by_frame
            as next_local_y_smoothed,
        lag(int_quality_positions.lane_id) over by_frame as lag_lane_id,
        int_quality_positions.frame_id - row_number() over by_frame as run_key
    from int_quality_positions
    where int_quality_positions.local_y_smoothed is not null
    window by_frame as (
        partition by int_quality_positions.segment_key, int_quality_positions.vehicle_id
        order by int_quality_positions.frame_id
    )
),

rows_with_neighbours as (
    -- one of the two is empty: a build smooths every built segment or none
    select * from rows_raw_only
    union all
    select * from rows_both
),

rows_placed as (
    select
        rows_with_neighbours.*,
        coalesce(
            rows_with_neighbours.previous_frame_id = rows_with_neighbours.frame_id - 1
            and rows_with_neighbours.next_frame_id = rows_with_neighbours.frame_id + 1,
            false
        ) as is_interior
    from rows_with_neighbours
),

rows_derived as (
    select
        rows_placed.segment_key,
        rows_placed.segment,
        rows_placed.vehicle_id,
        rows_placed.frame_id,
        rows_placed.run_key,
        rows_placed.lane_id,
        case
            when rows_placed.previous_frame_id = rows_placed.frame_id - 1
                then rows_placed.lag_lane_id
        end as previous_lane_id,
        rows_placed.v_vel,
        rows_placed.is_interior,
        rows_placed.local_y_smoothed is not null as has_smoothed,
        case
            when rows_placed.is_interior
                then (rows_placed.next_local_y - rows_placed.previous_local_y) / 0.2
        end as speed_fps,
        case
            when rows_placed.is_interior
                then (
                    rows_placed.next_local_y
                    - 2.0 * rows_placed.local_y
                    + rows_placed.previous_local_y
                )
                / 0.01
        end as accel_fps2,
        case
            when rows_placed.is_interior
                then (
                    rows_placed.next_local_y_smoothed
                    - rows_placed.previous_local_y_smoothed
                )
                / 0.2
        end as speed_fps_smoothed,
        case
            when rows_placed.is_interior
                then (
                    rows_placed.next_local_y_smoothed
                    - 2.0 * rows_placed.local_y_smoothed
                    + rows_placed.previous_local_y_smoothed
                )
                / 0.01
        end as accel_fps2_smoothed
    from rows_placed
)

select * from rows_derived
