-- int_cslstm_labels: the lateral and longitudinal manoeuvre of every row (docs/cslstm.md §3).
-- one row per (ds_id, vehicle_id, frame).
-- lat: 3 if lane[ub] > lane[i] or lane[i] > lane[lb], else 2 if either is <, else 1, with
--   ub = min(n - 1, i + $cslstm_lat_window_rows), lb = max(0, i - $cslstm_lat_window_rows).
-- lon: 1 at a track's first or last row; else 2 when v_fut / v_hist < $cslstm_braking_ratio,
--   v_hist over rows lb = max(0, i - $cslstm_lon_history_rows) .. i, v_fut over rows
--   i .. ub = min(n - 1, i + $cslstm_lon_future_rows). All FLOAT: x / 0 is +-inf, 0 / 0 NaN,
--   and NaN < 0.8 is false (DuckDB's NaN ordering does not touch `<` against a number).
-- task: cslstm
-- parameters: $cslstm_lat_window_rows, $cslstm_lon_history_rows, $cslstm_lon_future_rows,
--   $cslstm_braking_ratio
with

int_cslstm_rows as not materialized (
    select * from int_cslstm_rows
),

rows_windowed as (
    select
        int_cslstm_rows.ds_id,
        int_cslstm_rows.vehicle_id,
        int_cslstm_rows.frame,
        int_cslstm_rows.row_index,
        int_cslstm_rows.lane,
        int_cslstm_rows.local_y,
        coalesce(
            lead(int_cslstm_rows.lane, $cslstm_lat_window_rows) over by_frame,
            last_value(int_cslstm_rows.lane) over whole_track
        ) as lat_lane_ub,
        coalesce(
            lag(int_cslstm_rows.lane, $cslstm_lat_window_rows) over by_frame,
            first_value(int_cslstm_rows.lane) over whole_track
        ) as lat_lane_lb,
        coalesce(
            lead(int_cslstm_rows.local_y, $cslstm_lon_future_rows) over by_frame,
            last_value(int_cslstm_rows.local_y) over whole_track
        ) as lon_y_ub,
        coalesce(
            lag(int_cslstm_rows.local_y, $cslstm_lon_history_rows) over by_frame,
            first_value(int_cslstm_rows.local_y) over whole_track
        ) as lon_y_lb,
        least(int_cslstm_rows.n_rows - 1, int_cslstm_rows.row_index + $cslstm_lon_future_rows)
            as lon_ub,
        greatest(0, int_cslstm_rows.row_index - $cslstm_lon_history_rows) as lon_lb
    from int_cslstm_rows
    window
        by_frame as (
            partition by int_cslstm_rows.ds_id, int_cslstm_rows.vehicle_id
            order by int_cslstm_rows.frame
        ),
        whole_track as (
            partition by int_cslstm_rows.ds_id, int_cslstm_rows.vehicle_id
            order by int_cslstm_rows.frame
            rows between unbounded preceding and unbounded following
        )
),

speeds as (
    select
        rows_windowed.*,
        (rows_windowed.local_y - rows_windowed.lon_y_lb)
        / (rows_windowed.row_index - rows_windowed.lon_lb)::float as v_hist,
        (rows_windowed.lon_y_ub - rows_windowed.local_y)
        / (rows_windowed.lon_ub - rows_windowed.row_index)::float as v_fut
    from rows_windowed
),

labelled as (
    select
        speeds.ds_id,
        speeds.vehicle_id,
        speeds.frame,
        case
            when speeds.lat_lane_ub > speeds.lane or speeds.lane > speeds.lat_lane_lb then 3
            when speeds.lat_lane_ub < speeds.lane or speeds.lane < speeds.lat_lane_lb then 2
            else 1
        end::tinyint as lat_maneuver,
        case
            when speeds.lon_ub = speeds.row_index or speeds.lon_lb = speeds.row_index then 1
            when (speeds.v_fut / speeds.v_hist)::float < $cslstm_braking_ratio then 2
            else 1
        end::tinyint as lon_maneuver,
        speeds.v_hist,
        speeds.v_fut
    from speeds
)

select * from labelled
