-- int_quality_checks: the five plausibility checks of one recording's positions, each
-- as a count and what it is taken over.
-- one row per (segment, positions); positions 'raw' or, in a smoothed build, 'smoothed'.
-- Over interior rows (int_quality_derivatives):
--   hard_acceleration   |accel_fps2| x 0.3048 > $quality_max_accel_mps2
--   backward_motion     speed_fps < 0
--   speed_disagreement  |v_vel - speed_fps| > $quality_max_speed_gap_fps
-- Over all rows: overlap, a row whose front is inside the vehicle ahead in its lane at its
-- frame: with the smallest local_y above its own in the same segment, frame and lane
-- (several rows there: the smallest vehicle_id's), local_y_ahead - v_length_ahead < local_y.
-- Over lane changes (a row whose lane differs from its run's previous row): lane_flicker,
-- a change after which the run is back in the lane it left within
-- $quality_flicker_frames frames (a row of the run at frame f + 1 .. f + that, in it).
-- Two passes over the rows, neither kept as a table: one along each vehicle for both
-- positions (int_quality_derivatives, counted in one group-by that also lists the few
-- lane changes) and one along each lane at each frame (the overlaps). The lanes are the
-- same for both positions, so their lane changes and flickers are counted once.
-- task: stp, mtp, cslstm
-- parameters: $quality_max_accel_mps2, $quality_max_speed_gap_fps, $quality_flicker_frames
with

int_quality_positions as not materialized (
    select * from int_quality_positions
),

int_quality_derivatives as not materialized (
    select * from int_quality_derivatives
),

stg_segments as not materialized (
    select * from stg_segments
),

segments_built as (
    -- segment_key as in int_quality_positions, so that the passes below carry integers only
    select
        stg_segments.segment,
        stg_segments.segment_key
    from stg_segments
    where stg_segments.is_built
),

names as (
    select
        segments_built.*,
        positions.positions,
        positions.positions_key
    from segments_built
    cross join (values ('raw', 0), ('smoothed', 1)) as positions (positions, positions_key)
),

row_counts as (
    -- both positions' row checks in one read of the rows
    select
        int_quality_derivatives.segment_key,
        bool_or(int_quality_derivatives.has_smoothed) as has_smoothed,
        count(*) as rows,
        count(*) filter (where int_quality_derivatives.is_interior) as interior_rows,
        count(*) filter (
            where abs(int_quality_derivatives.accel_fps2) * 0.3048 > $quality_max_accel_mps2
        ) as hard_acceleration,
        count(*) filter (where int_quality_derivatives.speed_fps < 0) as backward_motion,
        count(*) filter (
            where abs(int_quality_derivatives.v_vel - int_quality_derivatives.speed_fps)
            > $quality_max_speed_gap_fps
        ) as speed_disagreement,
        count(*) filter (
            where abs(int_quality_derivatives.accel_fps2_smoothed) * 0.3048
            > $quality_max_accel_mps2
        ) as hard_acceleration_smoothed,
        count(*) filter (
            where int_quality_derivatives.speed_fps_smoothed < 0
        ) as backward_motion_smoothed,
        count(*) filter (
            where abs(int_quality_derivatives.v_vel - int_quality_derivatives.speed_fps_smoothed)
            > $quality_max_speed_gap_fps
        ) as speed_disagreement_smoothed,
        -- the lane changes, listed here so that the rows are read once
        list({
            'vehicle_id': int_quality_derivatives.vehicle_id,
            'run_key': int_quality_derivatives.run_key,
            'frame_id': int_quality_derivatives.frame_id,
            'lane_id': int_quality_derivatives.lane_id,
            'previous_lane_id': int_quality_derivatives.previous_lane_id
        }) filter (
            where int_quality_derivatives.lane_id <> int_quality_derivatives.previous_lane_id
        ) as changes
    from int_quality_derivatives
    group by int_quality_derivatives.segment_key
),

row_checks as (
    -- one row per kind of positions: the raw ones, and the smoothed ones where present
    select
        row_counts.segment_key,
        positions.positions_key,
        row_counts.rows,
        row_counts.interior_rows,
        case
            when positions.positions_key = 0 then row_counts.hard_acceleration
            else row_counts.hard_acceleration_smoothed
        end as hard_acceleration,
        case
            when positions.positions_key = 0 then row_counts.backward_motion
            else row_counts.backward_motion_smoothed
        end as backward_motion,
        case
            when positions.positions_key = 0 then row_counts.speed_disagreement
            else row_counts.speed_disagreement_smoothed
        end as speed_disagreement
    from row_counts
    cross join (values (0), (1)) as positions (positions_key)
    where positions.positions_key = 0 or row_counts.has_smoothed
),

places_packed as not materialized (
    -- frames below 2^21 and lanes below 2^10 (every NGSIM recording's): the place packed
    -- into 63 bits, which a window sorts about twice as fast as the four columns
    select
        int_quality_positions.*,
        (int_quality_positions.segment_key::bigint * 4194304 + int_quality_positions.frame_id)
        * 1024
        + int_quality_positions.lane_id as place_key
    from int_quality_positions
    where
        int_quality_positions.frame_id between 0 and 2097151
        and int_quality_positions.lane_id between 0 and 1023
),

places_raw_only_ahead as (
    -- a default build's rows: each with the next row up its lane at its frame (ties in
    -- local_y by vehicle_id); only the packed place goes through the sort, the keys are
    -- read back from it
    select
        (places_packed.place_key // 4294967296)::integer as segment_key,
        0 as positions_key,
        places_packed.place_key,
        null::integer as frame_id,
        null::integer as lane_id,
        places_packed.local_y,
        lag(places_packed.local_y) over by_place as local_y_behind,
        lead(places_packed.local_y) over by_place as local_y_next,
        lead(places_packed.v_length) over by_place as v_length_next
    from places_packed
    where places_packed.local_y_smoothed is null
    window by_place as (
        partition by places_packed.place_key
        order by places_packed.local_y, places_packed.vehicle_id
    )
),

places_packed_ahead as materialized (
    -- a smoothed build's rows: the same in the raw positions' order, with the smoothed
    -- positions of the neighbours in that order; no row in a default build. Kept
    -- (materialized) because four CTEs below read it, and a window is not worth redoing
    select
        (places_packed.place_key // 4294967296)::integer as segment_key,
        places_packed.place_key,
        places_packed.vehicle_id,
        places_packed.local_y,
        places_packed.local_y_smoothed,
        places_packed.v_length,
        lag(places_packed.local_y) over by_place as local_y_behind,
        lead(places_packed.local_y) over by_place as local_y_next,
        lead(places_packed.v_length) over by_place as v_length_next,
        lag(places_packed.local_y_smoothed) over by_place as local_y_smoothed_behind,
        lead(places_packed.local_y_smoothed) over by_place as local_y_smoothed_next,
        lead(places_packed.vehicle_id) over by_place as vehicle_id_next
    from places_packed
    where places_packed.local_y_smoothed is not null
    window by_place as (
        partition by places_packed.place_key
        order by places_packed.local_y, places_packed.vehicle_id
    )
),

places_reordered as (
    -- the places whose smoothed positions are not in the raw ones' order (rare: vehicles
    -- closer than the smoothing moves them); none in a default build
    select distinct places_packed_ahead.place_key
    from places_packed_ahead
    where
        places_packed_ahead.local_y_smoothed_next < places_packed_ahead.local_y_smoothed
        or (
            places_packed_ahead.local_y_smoothed_next = places_packed_ahead.local_y_smoothed
            and places_packed_ahead.vehicle_id_next < places_packed_ahead.vehicle_id
        )
),

places_raw_ahead as (
    select
        places_packed_ahead.segment_key,
        0 as positions_key,
        places_packed_ahead.place_key,
        null::integer as frame_id,
        null::integer as lane_id,
        places_packed_ahead.local_y,
        places_packed_ahead.local_y_behind,
        places_packed_ahead.local_y_next,
        places_packed_ahead.v_length_next
    from places_packed_ahead
),

places_smoothed_ahead as (
    -- where the smoothed positions keep the raw ones' order, the raw neighbours are theirs:
    -- no second sort of every row
    select
        places_packed_ahead.segment_key,
        1 as positions_key,
        places_packed_ahead.place_key,
        null::integer as frame_id,
        null::integer as lane_id,
        places_packed_ahead.local_y_smoothed as local_y,
        places_packed_ahead.local_y_smoothed_behind as local_y_behind,
        places_packed_ahead.local_y_smoothed_next as local_y_next,
        places_packed_ahead.v_length_next
    from places_packed_ahead
    anti join places_reordered
        on places_packed_ahead.place_key = places_reordered.place_key
    where places_packed_ahead.local_y_smoothed is not null
),

places_resorted_ahead as (
    -- the reordered places, sorted on their smoothed positions
    select
        places_packed_ahead.segment_key,
        1 as positions_key,
        places_packed_ahead.place_key,
        null::integer as frame_id,
        null::integer as lane_id,
        places_packed_ahead.local_y_smoothed as local_y,
        lag(places_packed_ahead.local_y_smoothed) over by_place as local_y_behind,
        lead(places_packed_ahead.local_y_smoothed) over by_place as local_y_next,
        lead(places_packed_ahead.v_length) over by_place as v_length_next
    from places_packed_ahead
    semi join places_reordered
        on places_packed_ahead.place_key = places_reordered.place_key
    window by_place as (
        partition by places_packed_ahead.place_key
        order by places_packed_ahead.local_y_smoothed, places_packed_ahead.vehicle_id
    )
),

positions_unpacked as (
    -- the places of other frames and lanes, each row once per kind of positions
    select
        int_quality_positions.segment_key,
        positions.positions_key,
        int_quality_positions.vehicle_id,
        int_quality_positions.frame_id,
        int_quality_positions.lane_id,
        case
            when positions.positions_key = 0 then int_quality_positions.local_y
            else int_quality_positions.local_y_smoothed
        end as local_y,
        int_quality_positions.v_length
    from int_quality_positions
    cross join (values (0), (1)) as positions (positions_key)
    where
        (
            int_quality_positions.frame_id not between 0 and 2097151
            or int_quality_positions.lane_id not between 0 and 1023
        )
        and (positions.positions_key = 0 or int_quality_positions.local_y_smoothed is not null)
),

places_other_ahead as (
    -- sorted on their four columns
    select
        positions_unpacked.segment_key,
        positions_unpacked.positions_key,
        null::bigint as place_key,
        positions_unpacked.frame_id,
        positions_unpacked.lane_id,
        positions_unpacked.local_y,
        lag(positions_unpacked.local_y) over by_place as local_y_behind,
        lead(positions_unpacked.local_y) over by_place as local_y_next,
        lead(positions_unpacked.v_length) over by_place as v_length_next
    from positions_unpacked
    window by_place as (
        partition by
            positions_unpacked.positions_key,
            positions_unpacked.segment_key,
            positions_unpacked.frame_id,
            positions_unpacked.lane_id
        order by positions_unpacked.local_y, positions_unpacked.vehicle_id
    )
),

places_ahead as (
    select * from places_raw_only_ahead
    union all
    select * from places_raw_ahead
    union all
    select * from places_smoothed_ahead
    union all
    select * from places_resorted_ahead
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
        row_counts.segment_key,
        unnest(row_counts.changes) as change
    from row_counts
),

lane_changes as (
    select
        lane_changes_listed.segment_key,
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
        lane_changes.vehicle_id,
        lane_changes.frame_id
    from lane_changes
    semi join lane_changes as returns
        on lane_changes.segment_key = returns.segment_key
        and lane_changes.vehicle_id = returns.vehicle_id
        and lane_changes.run_key = returns.run_key
        and lane_changes.previous_lane_id = returns.lane_id
        and lane_changes.frame_id < returns.frame_id
        and returns.frame_id <= lane_changes.frame_id + $quality_flicker_frames
),

lane_checks as (
    select
        lane_changes.segment_key,
        count(*) as lane_changes,
        count(flickers.frame_id) as lane_flicker
    from lane_changes
    left join flickers
        on lane_changes.segment_key = flickers.segment_key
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
)

select * from checks
order by checks.segment, checks.positions
