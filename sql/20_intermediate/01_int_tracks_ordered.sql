-- int_tracks_ordered: the rows of the built segments, each with its predecessor in
-- frame order and the contiguous run of frames it belongs to.
-- one row per (segment, vehicle_id, frame_id).
-- A run is a maximal stretch of consecutive frames of one vehicle: a vehicle "has
-- every frame a .. b" exactly when one run covers [a, b] (docs/selection.md §3 history rules).
-- A run's bounds are one group-by and a join, not a second window over every row.
-- inspected as: view
-- parameters: none
with

int_tracks_positioned as not materialized (
    select * from int_tracks_positioned
),

tracks_built as (
    -- the columns the selection and the arrays read, of the built segments (all that
    -- int_tracks_positioned holds)
    select
        int_tracks_positioned.segment,
        int_tracks_positioned.vehicle_id,
        int_tracks_positioned.frame_id,
        int_tracks_positioned.lane_id,
        int_tracks_positioned.local_x,
        int_tracks_positioned.local_y,
        int_tracks_positioned.preceding,
        int_tracks_positioned.following,
        int_tracks_positioned.v_length,
        int_tracks_positioned.v_width
    from int_tracks_positioned
),

tracks_with_previous as (
    select
        tracks_built.*,
        lag(tracks_built.frame_id) over by_frame as previous_frame_id,
        lag(tracks_built.lane_id) over by_frame as previous_lane_id,
        lag(tracks_built.local_x) over by_frame as previous_local_x,
        lag(tracks_built.local_y) over by_frame as previous_local_y,
        -- constant within a run of consecutive frames (gaps-and-islands)
        tracks_built.frame_id - row_number() over by_frame as run_key
    from tracks_built
    window by_frame as (
        partition by tracks_built.segment, tracks_built.vehicle_id
        order by tracks_built.frame_id
    )
),

run_bounds as (
    select
        tracks_with_previous.segment,
        tracks_with_previous.vehicle_id,
        tracks_with_previous.run_key,
        min(tracks_with_previous.frame_id) as run_start_frame,
        max(tracks_with_previous.frame_id) as run_end_frame
    from tracks_with_previous
    group by all
),

tracks_with_runs as (
    select
        tracks_with_previous.* exclude (run_key),
        run_bounds.run_start_frame,
        run_bounds.run_end_frame
    from tracks_with_previous
    inner join run_bounds
        on tracks_with_previous.segment = run_bounds.segment
        and tracks_with_previous.vehicle_id = run_bounds.vehicle_id
        and tracks_with_previous.run_key = run_bounds.run_key
)

select * from tracks_with_runs
