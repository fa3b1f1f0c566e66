-- int_quality_rows: every row the checks read, with its place in its run, the lane of
-- the run's previous row and, on interior rows, the position-derived speed and
-- acceleration (dt = 0.1 s, the NGSIM frame rate; y = local_y, ft).
-- one row per (positions, segment, vehicle_id, frame_id).
-- A run is a maximal stretch of consecutive frames of one vehicle; a row is interior
-- when its run has the frames just before and after it. On interior rows
--   speed_fps = (y[f+1] - y[f-1]) / (2 dt),  accel_fps2 = (y[f+1] - 2 y[f] + y[f-1]) / dt^2
-- and null elsewhere. previous_lane_id is null on a run's first row.
-- A view: int_quality_checks reads it once (one window pass along each vehicle, on
-- integer keys; the text columns it does not read are never carried through the sort),
-- and int_quality_accelerations only when the plot asks for it.
-- materialised as: view
-- task: stp, mtp, cslstm
-- parameters: none
with

int_quality_positions as not materialized (
    select * from int_quality_positions
),

rows_with_neighbours as (
    select
        int_quality_positions.*,
        lag(int_quality_positions.frame_id) over by_frame as previous_frame_id,
        lead(int_quality_positions.frame_id) over by_frame as next_frame_id,
        lag(int_quality_positions.local_y) over by_frame as previous_local_y,
        lead(int_quality_positions.local_y) over by_frame as next_local_y,
        lag(int_quality_positions.lane_id) over by_frame as lag_lane_id,
        -- constant within a run of consecutive frames (gaps-and-islands)
        int_quality_positions.frame_id - row_number() over by_frame as run_key
    from int_quality_positions
    window by_frame as (
        partition by
            int_quality_positions.positions_key,
            int_quality_positions.segment_key,
            int_quality_positions.vehicle_id
        order by int_quality_positions.frame_id
    )
),

rows_derived as (
    select
        rows_with_neighbours.positions,
        rows_with_neighbours.positions_key,
        rows_with_neighbours.segment_key,
        rows_with_neighbours.segment,
        rows_with_neighbours.vehicle_id,
        rows_with_neighbours.frame_id,
        rows_with_neighbours.run_key,
        rows_with_neighbours.lane_id,
        case
            when rows_with_neighbours.previous_frame_id = rows_with_neighbours.frame_id - 1
                then rows_with_neighbours.lag_lane_id
        end as previous_lane_id,
        rows_with_neighbours.local_y,
        rows_with_neighbours.previous_local_y,
        rows_with_neighbours.next_local_y,
        rows_with_neighbours.v_vel,
        coalesce(
            rows_with_neighbours.previous_frame_id = rows_with_neighbours.frame_id - 1
            and rows_with_neighbours.next_frame_id = rows_with_neighbours.frame_id + 1,
            false
        ) as is_interior
    from rows_with_neighbours
),

rows_measured as (
    select
        rows_derived.* exclude (local_y, previous_local_y, next_local_y),
        case
            when rows_derived.is_interior
                then (rows_derived.next_local_y - rows_derived.previous_local_y) / 0.2
        end as speed_fps,
        case
            when rows_derived.is_interior
                then (
                    rows_derived.next_local_y
                    - 2.0 * rows_derived.local_y
                    + rows_derived.previous_local_y
                )
                / 0.01
        end as accel_fps2
    from rows_derived
)

select * from rows_measured
