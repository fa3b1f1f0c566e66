-- int_vehicles_summarised: what the target criteria measure, per vehicle.
-- one row per (segment, vehicle_id).
-- The lane change measured for T4/T5 is the vehicle's first one (a target has
-- exactly one). lateral_range_ft is max - min local_x over the rows present in
-- [lc_frame - $lateral_window_frames, lc_frame + $lateral_window_frames).
-- Differences are computed in DOUBLE, as the released code's float64 does.
-- parameters: $lateral_window_frames
with

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

int_lane_changes as not materialized (
    select * from int_lane_changes
),

vehicles as (
    select
        int_tracks_ordered.segment,
        int_tracks_ordered.vehicle_id,
        min(int_tracks_ordered.frame_id) as first_frame,
        max(int_tracks_ordered.frame_id) as last_frame,
        count(*) as n_rows,
        min(int_tracks_ordered.lane_id) as min_lane_id,
        max(int_tracks_ordered.lane_id) as max_lane_id,
        max(int_tracks_ordered.local_y) - min(int_tracks_ordered.local_y)
            as track_length_ft
    from int_tracks_ordered
    group by int_tracks_ordered.segment, int_tracks_ordered.vehicle_id
),

lane_change_counts as (
    select
        int_lane_changes.segment,
        int_lane_changes.vehicle_id,
        count(*) as n_lane_changes
    from int_lane_changes
    group by int_lane_changes.segment, int_lane_changes.vehicle_id
),

first_lane_changes as (
    select int_lane_changes.*
    from int_lane_changes
    where int_lane_changes.lane_change_number = 1
),

lateral_ranges as (
    select
        first_lane_changes.segment,
        first_lane_changes.vehicle_id,
        max(int_tracks_ordered.local_x) - min(int_tracks_ordered.local_x)
            as lateral_range_ft
    from first_lane_changes
    inner join int_tracks_ordered
        on first_lane_changes.segment = int_tracks_ordered.segment
        and first_lane_changes.vehicle_id = int_tracks_ordered.vehicle_id
        and int_tracks_ordered.frame_id >= first_lane_changes.lc_frame - $lateral_window_frames
        and int_tracks_ordered.frame_id < first_lane_changes.lc_frame + $lateral_window_frames
    group by first_lane_changes.segment, first_lane_changes.vehicle_id
),

vehicles_summarised as (
    select
        vehicles.*,
        coalesce(lane_change_counts.n_lane_changes, 0) as n_lane_changes,
        first_lane_changes.lc_frame,
        first_lane_changes.lc_direction,
        first_lane_changes.from_lane_id as lc_from_lane_id,
        first_lane_changes.to_lane_id as lc_to_lane_id,
        first_lane_changes.lc_local_y,
        lateral_ranges.lateral_range_ft
    from vehicles
    left join lane_change_counts
        on vehicles.segment = lane_change_counts.segment
        and vehicles.vehicle_id = lane_change_counts.vehicle_id
    left join first_lane_changes
        on vehicles.segment = first_lane_changes.segment
        and vehicles.vehicle_id = first_lane_changes.vehicle_id
    left join lateral_ranges
        on vehicles.segment = lateral_ranges.segment
        and vehicles.vehicle_id = lateral_ranges.vehicle_id
)

select * from vehicles_summarised
