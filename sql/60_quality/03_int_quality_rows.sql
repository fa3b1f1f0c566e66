-- int_quality_rows: int_quality_derivatives unfolded by kind of positions, for queries
-- and the acceleration histogram: 'raw' and, in a smoothed build, 'smoothed'.
-- one row per (positions, segment, vehicle_id, frame_id); positions_key 0 (raw) or 1.
-- speed_fps and accel_fps2 are those of the row's positions (null unless interior);
-- run_key, lane_id, previous_lane_id, v_vel and is_interior are the same for both.
-- materialised as: view
-- task: stp, mtp, cslstm
-- parameters: none
with

int_quality_derivatives as not materialized (
    select * from int_quality_derivatives
),

rows_by_positions as (
    select
        positions.positions,
        positions.positions_key,
        int_quality_derivatives.segment_key,
        int_quality_derivatives.segment,
        int_quality_derivatives.vehicle_id,
        int_quality_derivatives.frame_id,
        int_quality_derivatives.run_key,
        int_quality_derivatives.lane_id,
        int_quality_derivatives.previous_lane_id,
        int_quality_derivatives.v_vel,
        int_quality_derivatives.is_interior,
        case
            when positions.positions_key = 0 then int_quality_derivatives.speed_fps
            else int_quality_derivatives.speed_fps_smoothed
        end as speed_fps,
        case
            when positions.positions_key = 0 then int_quality_derivatives.accel_fps2
            else int_quality_derivatives.accel_fps2_smoothed
        end as accel_fps2
    from int_quality_derivatives
    cross join (values ('raw', 0), ('smoothed', 1)) as positions (positions, positions_key)
    where positions.positions_key = 0 or int_quality_derivatives.has_smoothed
)

select * from rows_by_positions
