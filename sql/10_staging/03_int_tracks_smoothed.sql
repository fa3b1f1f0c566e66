-- int_tracks_smoothed: the positions of the built segments smoothed by the symmetric
-- exponential moving average of Thiemann, Treiber & Kesting (2008), run by run.
-- one row per (segment, vehicle_id, frame_id); no rows unless $smoothing is 'sema'.
-- A run is a maximal stretch of consecutive frames of one vehicle. For the i-th of a
-- run's N rows (i = 1..N), with delta = $smoothing_window_s / 0.1 s (rows),
-- r = exp(-1 / delta) and D = min(round(3 delta), i - 1, N - i), the window shrinking
-- symmetrically at the ends:
--   s[i] = sum_{k=i-D..i+D} x[k] r^|i-k| / sum_{k=i-D..i+D} r^|i-k|
-- for x = local_x and local_y, in DOUBLE; local_x_raw, local_y_raw, lane_id, v_length and
-- v_vel as ingested (the smoothed report reads them from here).
-- Computed as x[i] + sum (x[k] - x[i]) r^|i-k| / sum r^|i-k| (the same value), with
-- x[k] - x[i] a sum of the steps between them, so that a standing vehicle (every step 0)
-- stays exactly where it is. Summed by parts, with s_j = x[j] - x[j-1],
--   sum_{k=i+1..i+D} (x[k] - x[i]) r^(k-i)
--     = (sum_{j=i+1..i+D} s_j r^(j-i) - r^(D+1) (x[i+D] - x[i])) / (1 - r)
-- and the same towards the past: each side one window sum of the steps, no list of
-- positions per row. The step of row j is summed as s_j r^(+-q_j), q_j its place in its
-- run counted from the start of its chunk of chunk_rows rows (so that r^q stays within
-- e^(+-500)), and scaled back by r^(-+q_i). A row whose window reaches into the next chunk
-- (only in a run longer than chunk_rows) takes the plain sum over its window instead.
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
    select
        kernel_size.*,
        exp(-1 / kernel_size.delta) as ratio,
        -- longer than four windows; r^q at most e^500, so that no weighted step overflows
        greatest(4 * kernel_size.reach + 4, floor(500 * kernel_size.delta)::integer)
            as chunk_rows
    from kernel_size
),

segments_numbered as (
    -- integer keys: the windows below sort them about twice as fast as the names
    select
        stg_segments.segment,
        row_number() over (order by stg_segments.segment)::integer as segment_key
    from stg_segments
    where stg_segments.is_built
),

tracks_stepped as (
    select
        segments_numbered.segment_key,
        stg_tracks.vehicle_id,
        stg_tracks.frame_id,
        stg_tracks.local_x,
        stg_tracks.local_y,
        stg_tracks.lane_id,
        stg_tracks.v_length,
        stg_tracks.v_vel,
        -- constant within a run of consecutive frames (gaps-and-islands)
        stg_tracks.frame_id - row_number() over by_vehicle as run_key,
        -- the steps into and out of the row; a window never reaches past its run
        stg_tracks.local_x - lag(stg_tracks.local_x) over by_vehicle as step_in_x,
        stg_tracks.local_y - lag(stg_tracks.local_y) over by_vehicle as step_in_y,
        lead(stg_tracks.local_x) over by_vehicle - stg_tracks.local_x as step_out_x,
        lead(stg_tracks.local_y) over by_vehicle - stg_tracks.local_y as step_out_y
    from stg_tracks
    inner join segments_numbered
        on stg_tracks.segment = segments_numbered.segment
    -- a default build reads no row here
    where $smoothing = 'sema'
    window by_vehicle as (
        partition by segments_numbered.segment_key, stg_tracks.vehicle_id
        order by stg_tracks.frame_id
    )
),

run_bounds as (
    select
        tracks_stepped.segment_key,
        tracks_stepped.vehicle_id,
        tracks_stepped.run_key,
        min(tracks_stepped.frame_id) as run_start_frame,
        max(tracks_stepped.frame_id) as run_end_frame
    from tracks_stepped
    group by all
),

tracks_reached as not materialized (
    -- recomputed where read (a join with few rows) rather than kept
    select
        tracks_stepped.*,
        least(
            kernel.reach,
            tracks_stepped.frame_id - run_bounds.run_start_frame,
            run_bounds.run_end_frame - tracks_stepped.frame_id
        ) as reach_rows,
        run_bounds.run_end_frame - run_bounds.run_start_frame + 1 as run_rows,
        (tracks_stepped.frame_id - run_bounds.run_start_frame) % kernel.chunk_rows
            as chunk_place
    from tracks_stepped
    inner join run_bounds
        on tracks_stepped.segment_key = run_bounds.segment_key
        and tracks_stepped.vehicle_id = run_bounds.vehicle_id
        and tracks_stepped.run_key = run_bounds.run_key
    cross join kernel
),

tracks_weighted as (
    -- each step weighted by r^q (into the row: the windows of the rows before it) or r^-q
    -- (out of it: the windows of the rows after it)
    select
        tracks_reached.* exclude (step_in_x, step_in_y, step_out_x, step_out_y, run_rows),
        exp(-tracks_reached.chunk_place / kernel.delta) as decay,
        tracks_reached.step_in_x * exp(-tracks_reached.chunk_place / kernel.delta)
            as ahead_x,
        tracks_reached.step_in_y * exp(-tracks_reached.chunk_place / kernel.delta)
            as ahead_y,
        tracks_reached.step_out_x * exp(tracks_reached.chunk_place / kernel.delta)
            as behind_x,
        tracks_reached.step_out_y * exp(tracks_reached.chunk_place / kernel.delta)
            as behind_y
    from tracks_reached
    cross join kernel
),

tracks_summed as (
    select
        tracks_weighted.* exclude (ahead_x, ahead_y, behind_x, behind_y),
        coalesce(sum(tracks_weighted.ahead_x) over ahead, 0) as ahead_x,
        coalesce(sum(tracks_weighted.ahead_y) over ahead, 0) as ahead_y,
        coalesce(sum(tracks_weighted.behind_x) over behind, 0) as behind_x,
        coalesce(sum(tracks_weighted.behind_y) over behind, 0) as behind_y,
        lead(tracks_weighted.local_x, tracks_weighted.reach_rows) over by_vehicle
        - tracks_weighted.local_x as span_ahead_x,
        lead(tracks_weighted.local_y, tracks_weighted.reach_rows) over by_vehicle
        - tracks_weighted.local_y as span_ahead_y,
        tracks_weighted.local_x
        - lag(tracks_weighted.local_x, tracks_weighted.reach_rows) over by_vehicle
            as span_behind_x,
        tracks_weighted.local_y
        - lag(tracks_weighted.local_y, tracks_weighted.reach_rows) over by_vehicle
            as span_behind_y
    from tracks_weighted
    window
        by_vehicle as (
            partition by tracks_weighted.segment_key, tracks_weighted.vehicle_id
            order by tracks_weighted.frame_id
        ),
        ahead as (
            partition by tracks_weighted.segment_key, tracks_weighted.vehicle_id
            order by tracks_weighted.frame_id
            rows between 1 following and tracks_weighted.reach_rows following
        ),
        behind as (
            partition by tracks_weighted.segment_key, tracks_weighted.vehicle_id
            order by tracks_weighted.frame_id
            rows between tracks_weighted.reach_rows preceding and 1 preceding
        )
),

tracks_straddling as (
    -- the rows whose window reaches into the next chunk, once per row of their window
    select
        tracks_reached.segment_key,
        tracks_reached.vehicle_id,
        tracks_reached.frame_id,
        tracks_reached.local_x,
        tracks_reached.local_y,
        unnest(range(-tracks_reached.reach_rows, tracks_reached.reach_rows + 1))
            as offset_rows
    from tracks_reached
    cross join kernel
    where
        tracks_reached.run_rows > kernel.chunk_rows
        and (
            tracks_reached.chunk_place < tracks_reached.reach_rows
            or tracks_reached.chunk_place + tracks_reached.reach_rows >= kernel.chunk_rows
        )
),

tracks_near_chunk_ends as (
    -- the rows such windows can reach: within two windows of a chunk's end
    select
        tracks_reached.segment_key,
        tracks_reached.vehicle_id,
        tracks_reached.frame_id,
        tracks_reached.local_x,
        tracks_reached.local_y
    from tracks_reached
    cross join kernel
    where
        tracks_reached.run_rows > kernel.chunk_rows
        and (
            tracks_reached.chunk_place < 2 * kernel.reach
            or tracks_reached.chunk_place >= kernel.chunk_rows - 2 * kernel.reach
        )
),

straddling_smoothed as (
    -- summed in the window's order (lists), so that the bytes do not depend on threads
    select
        tracks_straddling.segment_key,
        tracks_straddling.vehicle_id,
        tracks_straddling.frame_id,
        tracks_straddling.local_x
        + list_dot_product(
            list(
                near.local_x - tracks_straddling.local_x
                order by tracks_straddling.offset_rows
            ),
            list(
                exp(-abs(tracks_straddling.offset_rows) / kernel.delta)
                order by tracks_straddling.offset_rows
            )
        )
        / list_sum(
            list(
                exp(-abs(tracks_straddling.offset_rows) / kernel.delta)
                order by tracks_straddling.offset_rows
            )
        ) as local_x,
        tracks_straddling.local_y
        + list_dot_product(
            list(
                near.local_y - tracks_straddling.local_y
                order by tracks_straddling.offset_rows
            ),
            list(
                exp(-abs(tracks_straddling.offset_rows) / kernel.delta)
                order by tracks_straddling.offset_rows
            )
        )
        / list_sum(
            list(
                exp(-abs(tracks_straddling.offset_rows) / kernel.delta)
                order by tracks_straddling.offset_rows
            )
        ) as local_y
    from tracks_straddling
    inner join tracks_near_chunk_ends as near
        on tracks_straddling.segment_key = near.segment_key
        and tracks_straddling.vehicle_id = near.vehicle_id
        and tracks_straddling.frame_id + tracks_straddling.offset_rows = near.frame_id
    cross join kernel
    group by
        tracks_straddling.segment_key,
        tracks_straddling.vehicle_id,
        tracks_straddling.frame_id,
        tracks_straddling.local_x,
        tracks_straddling.local_y
),

tracks_sides as (
    -- sum (x[k] - x[i]) r^|i-k| over the window, times (1 - r)
    select
        tracks_summed.*,
        tracks_summed.ahead_x / tracks_summed.decay
        - tracks_summed.behind_x * tracks_summed.decay
        - exp(-(tracks_summed.reach_rows + 1) / kernel.delta)
        * (tracks_summed.span_ahead_x - tracks_summed.span_behind_x) as pull_x,
        tracks_summed.ahead_y / tracks_summed.decay
        - tracks_summed.behind_y * tracks_summed.decay
        - exp(-(tracks_summed.reach_rows + 1) / kernel.delta)
        * (tracks_summed.span_ahead_y - tracks_summed.span_behind_y) as pull_y,
        -- sum r^|i-k| over the window, times (1 - r)
        1 - kernel.ratio
        + 2 * kernel.ratio * (1 - exp(-tracks_summed.reach_rows / kernel.delta)) as weight
    from tracks_summed
    cross join kernel
),

tracks_smoothed as (
    select
        segments_numbered.segment,
        tracks_sides.vehicle_id,
        tracks_sides.frame_id,
        coalesce(
            straddling_smoothed.local_x,
            tracks_sides.local_x + tracks_sides.pull_x / tracks_sides.weight
        ) as local_x,
        coalesce(
            straddling_smoothed.local_y,
            tracks_sides.local_y + tracks_sides.pull_y / tracks_sides.weight
        ) as local_y,
        tracks_sides.local_x as local_x_raw,
        tracks_sides.local_y as local_y_raw,
        tracks_sides.lane_id,
        tracks_sides.v_length,
        tracks_sides.v_vel
    from tracks_sides
    inner join segments_numbered
        on tracks_sides.segment_key = segments_numbered.segment_key
    left join straddling_smoothed
        on tracks_sides.segment_key = straddling_smoothed.segment_key
        and tracks_sides.vehicle_id = straddling_smoothed.vehicle_id
        and tracks_sides.frame_id = straddling_smoothed.frame_id
)

select * from tracks_smoothed
