-- int_tracks_smoothed: the positions of the built segments smoothed by the symmetric
-- exponential moving average of Thiemann, Treiber & Kesting (2008), run by run.
-- one row per (segment, vehicle_id, frame_id); no rows unless $smoothing is 'sema'.
-- A run is a maximal stretch of consecutive frames of one vehicle. For the i-th of a
-- run's N rows (i = 1..N), with delta = $smoothing_window_s / 0.1 s (rows) and
-- D = min(round(3 delta), i - 1, N - i), the window shrinking symmetrically at the ends:
--   s[i] = sum_{k=i-D..i+D} x[k] exp(-|i-k| / delta) / sum_{k=i-D..i+D} exp(-|i-k| / delta)
-- for x = local_x and local_y, in DOUBLE, computed as x[i] + sum (x[k] - x[i]) w / sum w
-- (the same value) so that a standing vehicle stays exactly where it is; local_x_raw,
-- local_y_raw as ingested.
-- round() takes halves away from zero. Lane ids are not read, so never changed.
-- task: stp, mtp, cslstm
-- parameters: $smoothing, $smoothing_window_s
with

stg_tracks as not materialized (
    select * from stg_tracks
),

stg_segments as not materialized (
    select * from stg_segments
),

kernel_size as (
    select
        $smoothing_window_s / 0.1 as delta,
        round(3 * $smoothing_window_s / 0.1)::integer as reach
),

kernel as (
    -- the weights exp(-|m| / delta) for m = -reach .. reach, listed once
    select
        kernel_size.*,
        list_transform(
            range(-kernel_size.reach, kernel_size.reach + 1),
            lambda m: exp(-abs(m) / kernel_size.delta)
        ) as weights
    from kernel_size
),

tracks_built as (
    select
        stg_tracks.segment,
        stg_tracks.vehicle_id,
        stg_tracks.frame_id,
        stg_tracks.local_x,
        stg_tracks.local_y,
        -- constant within a run of consecutive frames (gaps-and-islands)
        stg_tracks.frame_id
        - row_number() over (
            partition by stg_tracks.segment, stg_tracks.vehicle_id
            order by stg_tracks.frame_id
        ) as run_key
    from stg_tracks
    semi join stg_segments
        on stg_tracks.segment = stg_segments.segment
        and stg_segments.is_built
    -- a default build reads no row here
    where $smoothing = 'sema'
),

tracks_reached as (
    select
        tracks_built.*,
        least(
            kernel.reach,
            row_number() over by_run - 1,
            count(*) over whole_run - row_number() over by_run
        ) as reach_rows
    from tracks_built
    cross join kernel
    window
        by_run as (
            partition by tracks_built.segment, tracks_built.vehicle_id, tracks_built.run_key
            order by tracks_built.frame_id
        ),
        whole_run as (
            partition by tracks_built.segment, tracks_built.vehicle_id, tracks_built.run_key
        )
),

tracks_windowed as (
    select
        tracks_reached.segment,
        tracks_reached.vehicle_id,
        tracks_reached.frame_id,
        tracks_reached.local_x,
        tracks_reached.local_y,
        list(tracks_reached.local_x) over near as xs,
        list(tracks_reached.local_y) over near as ys,
        -- the kernel's middle 2 D + 1 weights
        list_slice(
            kernel.weights,
            kernel.reach + 1 - tracks_reached.reach_rows,
            kernel.reach + 1 + tracks_reached.reach_rows
        ) as weights
    from tracks_reached
    cross join kernel
    window near as (
        partition by tracks_reached.segment, tracks_reached.vehicle_id, tracks_reached.run_key
        order by tracks_reached.frame_id
        rows between tracks_reached.reach_rows preceding and tracks_reached.reach_rows following
    )
),

tracks_smoothed as (
    select
        tracks_windowed.segment,
        tracks_windowed.vehicle_id,
        tracks_windowed.frame_id,
        tracks_windowed.local_x
        + list_dot_product(
            list_transform(tracks_windowed.xs, lambda x: x - tracks_windowed.local_x),
            tracks_windowed.weights
        )
        / list_sum(tracks_windowed.weights) as local_x,
        tracks_windowed.local_y
        + list_dot_product(
            list_transform(tracks_windowed.ys, lambda y: y - tracks_windowed.local_y),
            tracks_windowed.weights
        )
        / list_sum(tracks_windowed.weights) as local_y,
        tracks_windowed.local_x as local_x_raw,
        tracks_windowed.local_y as local_y_raw
    from tracks_windowed
)

select * from tracks_smoothed
