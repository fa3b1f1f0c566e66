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
-- Two passes over the rows, neither kept as a table: one along each vehicle
-- (int_quality_rows, counted in one group-by that also lists the few lane changes) and
-- one along each lane at each frame (the overlaps).
-- task: stp, mtp, cslstm
-- parameters: $quality_max_accel_mps2, $quality_max_speed_gap_fps, $quality_flicker_frames
with

int_quality_positions as not materialized (
    select * from int_quality_positions
),

int_quality_rows as not materialized (
    select * from int_quality_rows
),

stg_segments as not materialized (
    select * from stg_segments
),

segments_numbered as (
    -- numbered as in int_quality_positions, so that the passes below carry integers only
    select
        stg_segments.segment,
        row_number() over (order by stg_segments.segment)::integer as segment_key
    from stg_segments
    where stg_segments.is_built
),

names as (
    select
        segments_numbered.*,
        positions.positions,
        positions.positions_key
    from segments_numbered
    cross join (values ('raw', 0), ('smoothed', 1)) as positions (positions, positions_key)
),

row_checks as (
    select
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
        ) as speed_disagreement,
        -- the lane changes, listed here so that the rows are read once
        list({
            'vehicle_id': int_quality_rows.vehicle_id,
            'run_key': int_quality_rows.run_key,
            'frame_id': int_quality_rows.frame_id,
            'lane_id': int_quality_rows.lane_id,
            'previous_lane_id': int_quality_rows.previous_lane_id
        }) filter (
            where int_quality_rows.lane_id <> int_quality_rows.previous_lane_id
        ) as changes
    from int_quality_rows
    group by int_quality_rows.segment_key, int_quality_rows.positions_key
),

places_packed as (
    -- frames below 2^21 and lanes below 2^10 (every NGSIM recording's): the place packed
    -- into 63 bits, which a window sorts about twice as fast as the four columns
    select
        int_quality_positions.*,
        (
            (int_quality_positions.segment_key::bigint * 2 + int_quality_positions.positions_key)
            * 2097152
            + int_quality_positions.frame_id
        )
        * 1024
        + int_quality_positions.lane_id as place_key
    from int_quality_positions
    where
        int_quality_positions.frame_id between 0 and 2097151
        and int_quality_positions.lane_id between 0 and 1023
),

places_packed_ahead as (
    -- each row with the next row up its lane at its frame (ties in local_y by vehicle_id);
    -- only the packed place goes through the sort, the keys are read back from it
    select
        (places_packed.place_key // 4294967296)::integer as segment_key,
        ((places_packed.place_key // 2147483648) % 2)::integer as positions_key,
        places_packed.place_key,
        null::integer as frame_id,
        null::integer as lane_id,
        places_packed.local_y,
        lag(places_packed.local_y) over by_place as local_y_behind,
        lead(places_packed.local_y) over by_place as local_y_next,
        lead(places_packed.v_length) over by_place as v_length_next
    from places_packed
    window by_place as (
        partition by places_packed.place_key
        order by places_packed.local_y, places_packed.vehicle_id
    )
),

places_other_ahead as (
    -- the same for the places of other frames and lanes, sorted on their four columns
    select
        int_quality_positions.segment_key,
        int_quality_positions.positions_key,
        null::bigint as place_key,
        int_quality_positions.frame_id,
        int_quality_positions.lane_id,
        int_quality_positions.local_y,
        lag(int_quality_positions.local_y) over by_place as local_y_behind,
        lead(int_quality_positions.local_y) over by_place as local_y_next,
        lead(int_quality_positions.v_length) over by_place as v_length_next
    from int_quality_positions
    where
        int_quality_positions.frame_id not between 0 and 2097151
        or int_quality_positions.lane_id not between 0 and 1023
    window by_place as (
        partition by
            int_quality_positions.positions_key,
            int_quality_positions.segment_key,
            int_quality_positions.frame_id,
            int_quality_positions.lane_id
        order by int_quality_positions.local_y, int_quality_positions.vehicle_id
    )
),

places_ahead as (
    select * from places_packed_ahead
    union all
    select * from places_other_ahead
),

places_tied as (
    select
        places_ahead.*,
        coalesce(
            places_ahead.local_y_behind = places_ahead.local_y
            or places_ahead.local_y_next = places_ahead.local_y,
            false
        ) as is_tied
    from places_ahead
),

place_overlaps as (
    -- a row sharing its local_y with no other: the next row is the one ahead, and all such
    -- rows of a recording form one group; rows sharing a local_y (rare) form a group of
    -- their own, in which only the last has a next row above them: all take that row
    select
        places_tied.segment_key,
        places_tied.positions_key,
        places_tied.is_tied,
        case when places_tied.is_tied then places_tied.place_key end as tied_place_key,
        case when places_tied.is_tied then places_tied.frame_id end as tied_frame_id,
        case when places_tied.is_tied then places_tied.lane_id end as tied_lane_id,
        case when places_tied.is_tied then places_tied.local_y end as tied_local_y,
        count(*) as rows_here,
        count(*) filter (
            where places_tied.local_y_next > places_tied.local_y
            and places_tied.local_y_next - places_tied.v_length_next < places_tied.local_y
        ) as overlapping
    from places_tied
    group by all
),

row_overlaps as (
    select
        place_overlaps.segment_key,
        place_overlaps.positions_key,
        sum(
            case
                when not place_overlaps.is_tied then place_overlaps.overlapping
                when place_overlaps.overlapping > 0 then place_overlaps.rows_here
                else 0
            end
        ) as overlap
    from place_overlaps
    group by all
),

lane_changes_listed as (
    select
        row_checks.segment_key,
        row_checks.positions_key,
        unnest(row_checks.changes) as change
    from row_checks
),

lane_changes as (
    select
        lane_changes_listed.segment_key,
        lane_changes_listed.positions_key,
        lane_changes_listed.change.vehicle_id,
        lane_changes_listed.change.run_key,
        lane_changes_listed.change.frame_id,
        lane_changes_listed.change.lane_id,
        lane_changes_listed.change.previous_lane_id
    from lane_changes_listed
),

flickers as (
    -- back in the lane it left: a later change of the same run into that lane
    select
        lane_changes.segment_key,
        lane_changes.positions_key,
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
        lane_changes.segment_key,
        lane_changes.positions_key,
        count(*) as lane_changes,
        count(flickers.frame_id) as lane_flicker
    from lane_changes
    left join flickers
        on lane_changes.segment_key = flickers.segment_key
        and lane_changes.positions_key = flickers.positions_key
        and lane_changes.vehicle_id = flickers.vehicle_id
        and lane_changes.frame_id = flickers.frame_id
    group by all
),

checks as (
    select
        names.segment,
        names.positions,
        row_checks.rows,
        row_checks.interior_rows,
        coalesce(lane_checks.lane_changes, 0) as lane_changes,
        row_checks.hard_acceleration,
        row_checks.backward_motion,
        row_checks.speed_disagreement,
        coalesce(row_overlaps.overlap, 0) as overlap,
        coalesce(lane_checks.lane_flicker, 0) as lane_flicker
    from row_checks
    inner join names
        on row_checks.segment_key = names.segment_key
        and row_checks.positions_key = names.positions_key
    left join row_overlaps
        on row_checks.segment_key = row_overlaps.segment_key
        and row_checks.positions_key = row_overlaps.positions_key
    left join lane_checks
        on row_checks.segment_key = lane_checks.segment_key
        and row_checks.positions_key = lane_checks.positions_key
)

select * from checks
order by checks.segment, checks.positions
