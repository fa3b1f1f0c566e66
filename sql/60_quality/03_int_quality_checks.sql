-- int_quality_checks: the five plausibility checks of one recording's positions, each
-- as a count and what it is taken over.
-- one row per (segment, positions); positions 'raw' or, in a smoothed build, 'smoothed'.
-- Over interior rows (int_quality_rows):
--   hard_acceleration   |accel_fps2| x 0.3048 > $quality_max_accel_mps2
--   backward_motion     speed_fps < 0
--   speed_disagreement  |v_vel - speed_fps| > $quality_max_speed_gap_fps
-- Over all rows: overlap, a row whose front is inside the vehicle ahead in its lane at its
-- frame: with the smallest local_y above its own in the same segment, frame and lane
-- (several rows there: the smallest vehicle_id's), local_y_ahead - v_length_ahead < local_y.
-- Over lane changes (a row whose lane differs from its run's previous row): lane_flicker,
-- a change after which the run is back in the lane it left within
-- $quality_flicker_frames frames (a row of the run at frame f + 1 .. f + that, in it).
-- task: stp, mtp, cslstm
-- parameters: $quality_max_accel_mps2, $quality_max_speed_gap_fps, $quality_flicker_frames
with

int_quality_positions as not materialized (
    select * from int_quality_positions
),

int_quality_rows as not materialized (
    select * from int_quality_rows
),

row_checks as (
    select
        int_quality_rows.segment,
        int_quality_rows.positions,
        int_quality_rows.segment_key,
        int_quality_rows.positions_key,
        count(*) as rows,
        count(*) filter (where int_quality_rows.is_interior) as interior_rows,
        count(*) filter (
            where abs(int_quality_rows.accel_fps2) * 0.3048 > $quality_max_accel_mps2
        ) as hard_acceleration,
        count(*) filter (where int_quality_rows.speed_fps < 0) as backward_motion,
        count(*) filter (
            where abs(int_quality_rows.v_vel - int_quality_rows.speed_fps)
            > $quality_max_speed_gap_fps
        ) as speed_disagreement
    from int_quality_rows
    group by all
),

places_ahead as (
    -- each row with the next row up its lane at its frame (ties in local_y by vehicle_id)
    select
        int_quality_positions.positions_key,
        int_quality_positions.segment_key,
        int_quality_positions.frame_id,
        int_quality_positions.lane_id,
        int_quality_positions.local_y,
        lag(int_quality_positions.local_y) over by_place as local_y_behind,
        lead(int_quality_positions.local_y) over by_place as local_y_next,
        lead(int_quality_positions.v_length) over by_place as v_length_next
    from int_quality_positions
    window by_place as (
        partition by
            int_quality_positions.positions_key,
            int_quality_positions.segment_key,
            int_quality_positions.frame_id,
            int_quality_positions.lane_id
        order by int_quality_positions.local_y, int_quality_positions.vehicle_id
    )
),

overlap_alone as (
    -- a row sharing its local_y with no other: the next row is the one ahead
    select
        places_ahead.segment_key,
        places_ahead.positions_key,
        count(*) filter (
            where places_ahead.local_y_next - places_ahead.v_length_next < places_ahead.local_y
        ) as overlap
    from places_ahead
    where
        places_ahead.local_y_behind is distinct from places_ahead.local_y
        and places_ahead.local_y_next is distinct from places_ahead.local_y
    group by all
),

overlap_tied as (
    -- rows sharing a local_y (rare): all take the row after the last of them
    select
        places_ahead.segment_key,
        places_ahead.positions_key,
        places_ahead.frame_id,
        places_ahead.lane_id,
        places_ahead.local_y,
        count(*) as rows_here,
        bool_or(
            places_ahead.local_y_next > places_ahead.local_y
            and places_ahead.local_y_next - places_ahead.v_length_next < places_ahead.local_y
        ) as is_overlap
    from places_ahead
    where
        places_ahead.local_y_behind = places_ahead.local_y
        or places_ahead.local_y_next = places_ahead.local_y
    group by all
),

overlap_tied_counts as (
    select
        overlap_tied.segment_key,
        overlap_tied.positions_key,
        sum(overlap_tied.rows_here) filter (where overlap_tied.is_overlap) as overlap
    from overlap_tied
    group by all
),

row_overlaps as (
    select
        overlap_counts.segment_key,
        overlap_counts.positions_key,
        sum(overlap_counts.overlap) as overlap
    from (
        select * from overlap_alone
        union all
        select * from overlap_tied_counts
    ) as overlap_counts
    group by all
),

lane_changes as (
    select
        int_quality_rows.positions,
        int_quality_rows.positions_key,
        int_quality_rows.segment_key,
        int_quality_rows.segment,
        int_quality_rows.vehicle_id,
        int_quality_rows.run_key,
        int_quality_rows.frame_id,
        int_quality_rows.lane_id,
        int_quality_rows.previous_lane_id
    from int_quality_rows
    where int_quality_rows.lane_id <> int_quality_rows.previous_lane_id
),

flickers as (
    -- back in the lane it left: a later change of the same run into that lane
    select
        lane_changes.positions,
        lane_changes.segment,
        lane_changes.vehicle_id,
        lane_changes.frame_id
    from lane_changes
    semi join lane_changes as returns
        on lane_changes.positions_key = returns.positions_key
        and lane_changes.segment_key = returns.segment_key
        and lane_changes.vehicle_id = returns.vehicle_id
        and lane_changes.run_key = returns.run_key
        and lane_changes.previous_lane_id = returns.lane_id
        and lane_changes.frame_id < returns.frame_id
        and returns.frame_id <= lane_changes.frame_id + $quality_flicker_frames
),

lane_checks as (
    select
        lane_changes.segment,
        lane_changes.positions,
        count(*) as lane_changes,
        count(flickers.frame_id) as lane_flicker
    from lane_changes
    left join flickers
        on lane_changes.positions = flickers.positions
        and lane_changes.segment = flickers.segment
        and lane_changes.vehicle_id = flickers.vehicle_id
        and lane_changes.frame_id = flickers.frame_id
    group by all
),

checks as (
    select
        row_checks.segment,
        row_checks.positions,
        row_checks.rows,
        row_checks.interior_rows,
        coalesce(lane_checks.lane_changes, 0) as lane_changes,
        row_checks.hard_acceleration,
        row_checks.backward_motion,
        row_checks.speed_disagreement,
        coalesce(row_overlaps.overlap, 0) as overlap,
        coalesce(lane_checks.lane_flicker, 0) as lane_flicker
    from row_checks
    left join row_overlaps
        on row_checks.segment_key = row_overlaps.segment_key
        and row_checks.positions_key = row_overlaps.positions_key
    left join lane_checks
        on row_checks.segment = lane_checks.segment
        and row_checks.positions = lane_checks.positions
)

select * from checks
order by checks.segment, checks.positions
