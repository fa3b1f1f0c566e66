-- int_tracks_smoothed: the positions of the built segments smoothed by the symmetric
-- exponential moving average of Thiemann, Treiber & Kesting (2008), run by run.
-- one row per (segment, vehicle_id, frame_id); no rows unless the build smooths
-- (int_smoothing_kernel.smoothing 'sema').
-- A run is a maximal stretch of consecutive frames of one vehicle. For the i-th of a
-- run's N rows (i = 1..N), with delta and r = exp(-1 / delta) from int_smoothing_kernel
-- and D = min(reach, i - 1, N - i), the window shrinking symmetrically at the ends:
--   s[i] = sum_{k=i-D..i+D} x[k] r^|i-k| / sum_{k=i-D..i+D} r^|i-k|
-- for x = local_x and local_y, in DOUBLE; local_x_raw, local_y_raw as ingested, and the
-- other columns the tasks and the smoothed report read (lane_id, v_length, v_vel, v_width,
-- preceding, following), so that int_tracks_positioned reads this relation alone: carried
-- through the windows they cost a smoothed build less than a join back to stg_tracks.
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
-- Lane ids are not read, so never changed.
-- Kept in inspect.duckdb as its SQL: a copy of every row costs a smoothed build more
-- than recomputing it costs a query.
-- inspected as: view
-- task: stp, mtp, cslstm
-- parameters: none
with

stg_tracks as not materialized (
    select * from stg_tracks
),

stg_segments as not materialized (
    select * from stg_segments
),

int_smoothing_kernel as not materialized (
    select * from int_smoothing_kernel
),

segments_smoothed as (
    -- integer keys: the windows below sort them about twice as fast as the names; none
    -- unless the build smooths, so that a default build reads no row of the tracks here
    select
        stg_segments.segment,
        stg_segments.segment_key
    from stg_segments
    cross join int_smoothing_kernel
    where stg_segments.is_built and int_smoothing_kernel.smoothing = 'sema'
),

tracks_stepped as (
    select
        segments_smoothed.segment_key,
        -- one integer for (segment_key, vehicle_id), which the windows sort faster
        segments_smoothed.segment_key::bigint * 4294967296 + stg_tracks.vehicle_id
            as vehicle_key,
        stg_tracks.vehicle_id,
        stg_tracks.frame_id,
        stg_tracks.local_x,
        stg_tracks.local_y,
        stg_tracks.lane_id,
        stg_tracks.v_length,
        stg_tracks.v_vel,
        stg_tracks.v_width,
        stg_tracks.preceding,
        stg_tracks.following,
        -- constant within a run of consecutive frames (gaps-and-islands)
        stg_tracks.frame_id - row_number() over by_vehicle as run_key,
        -- the steps into and out of the row; a window never reaches past its run
        stg_tracks.local_x - lag(stg_tracks.local_x) over by_vehicle as step_in_x,
        stg_tracks.local_y - lag(stg_tracks.local_y) over by_vehicle as step_in_y,
        lead(stg_tracks.local_x) over by_vehicle - stg_tracks.local_x as step_out_x,
        lead(stg_tracks.local_y) over by_vehicle - stg_tracks.local_y as step_out_y
    from stg_tracks
    inner join segments_smoothed
        on stg_tracks.segment = segments_smoothed.segment
    window by_vehicle as (
        partition by segments_smoothed.segment_key::bigint * 4294967296 + stg_tracks.vehicle_id
        order by stg_tracks.frame_id
    )
),

run_bounds as (
    select
        tracks_stepped.vehicle_key,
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
            int_smoothing_kernel.reach,
            tracks_stepped.frame_id - run_bounds.run_start_frame,
            run_bounds.run_end_frame - tracks_stepped.frame_id
        ) as reach_rows,
        run_bounds.run_end_frame - run_bounds.run_start_frame + 1 as run_rows,
        (tracks_stepped.frame_id - run_bounds.run_start_frame) % int_smoothing_kernel.chunk_rows
            as chunk_place
    from tracks_stepped
    inner join run_bounds
        on tracks_stepped.vehicle_key = run_bounds.vehicle_key
        and tracks_stepped.run_key = run_bounds.run_key
    cross join int_smoothing_kernel
),

tracks_classed as not materialized (
    -- whether the row's window reaches into the next chunk (only in a run longer than
    -- chunk_rows): such a row takes the plain sum over its window (straddling_smoothed)
    select
        tracks_reached.*,
        coalesce(
            tracks_reached.run_rows > int_smoothing_kernel.chunk_rows
            and (
                tracks_reached.chunk_place < tracks_reached.reach_rows
                or tracks_reached.chunk_place + tracks_reached.reach_rows
                >= int_smoothing_kernel.chunk_rows
            ),
            false
        ) as is_straddling
    from tracks_reached
    cross join int_smoothing_kernel
),

tracks_weighted as (
    -- each step weighted by r^q (into the row: the windows of the rows before it) or r^-q
    -- (out of it: the windows of the rows after it)
    select
        tracks_classed.* exclude (step_in_x, step_in_y, step_out_x, step_out_y, run_rows),
        exp(-tracks_classed.chunk_place / int_smoothing_kernel.delta) as decay,
        tracks_classed.step_in_x * exp(-tracks_classed.chunk_place / int_smoothing_kernel.delta)
            as ahead_x,
        tracks_classed.step_in_y * exp(-tracks_classed.chunk_place / int_smoothing_kernel.delta)
            as ahead_y,
        tracks_classed.step_out_x * exp(tracks_classed.chunk_place / int_smoothing_kernel.delta)
            as behind_x,
        tracks_classed.step_out_y * exp(tracks_classed.chunk_place / int_smoothing_kernel.delta)
            as behind_y
    from tracks_classed
    cross join int_smoothing_kernel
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
            partition by tracks_weighted.vehicle_key
            order by tracks_weighted.frame_id
        ),
        ahead as (
            partition by tracks_weighted.vehicle_key
            order by tracks_weighted.frame_id
            rows between 1 following and tracks_weighted.reach_rows following
        ),
        behind as (
            partition by tracks_weighted.vehicle_key
            order by tracks_weighted.frame_id
            rows between tracks_weighted.reach_rows preceding and 1 preceding
        )
),

tracks_sides as (
    -- sum (x[k] - x[i]) r^|i-k| over the window, and sum r^|i-k|, both times (1 - r)
    select
        tracks_summed.*,
        tracks_summed.ahead_x / tracks_summed.decay
        - tracks_summed.behind_x * tracks_summed.decay
        - exp(-(tracks_summed.reach_rows + 1) / int_smoothing_kernel.delta)
        * (tracks_summed.span_ahead_x - tracks_summed.span_behind_x) as pull_x,
        tracks_summed.ahead_y / tracks_summed.decay
        - tracks_summed.behind_y * tracks_summed.decay
        - exp(-(tracks_summed.reach_rows + 1) / int_smoothing_kernel.delta)
        * (tracks_summed.span_ahead_y - tracks_summed.span_behind_y) as pull_y,
        1 - int_smoothing_kernel.ratio
        + 2
        * int_smoothing_kernel.ratio
        * (1 - exp(-tracks_summed.reach_rows / int_smoothing_kernel.delta)) as weight
    from tracks_summed
    cross join int_smoothing_kernel
    where not tracks_summed.is_straddling
),

summed_smoothed as (
    -- x[i] + sum (x[k] - x[i]) r^|i-k| / sum r^|i-k|
    select
        tracks_sides.segment_key,
        tracks_sides.vehicle_id,
        tracks_sides.frame_id,
        tracks_sides.local_x + tracks_sides.pull_x / tracks_sides.weight as local_x,
        tracks_sides.local_y + tracks_sides.pull_y / tracks_sides.weight as local_y,
        tracks_sides.local_x as local_x_raw,
        tracks_sides.local_y as local_y_raw,
        tracks_sides.lane_id,
        tracks_sides.v_length,
        tracks_sides.v_vel,
        tracks_sides.v_width,
        tracks_sides.preceding,
        tracks_sides.following
    from tracks_sides
),

tracks_straddling as (
    -- the rows whose window reaches into the next chunk, once per row of their window
    select
        tracks_classed.segment_key,
        tracks_classed.vehicle_key,
        tracks_classed.vehicle_id,
        tracks_classed.frame_id,
        tracks_classed.local_x,
        tracks_classed.local_y,
        tracks_classed.lane_id,
        tracks_classed.v_length,
        tracks_classed.v_vel,
        tracks_classed.v_width,
        tracks_classed.preceding,
        tracks_classed.following,
        unnest(range(-tracks_classed.reach_rows, tracks_classed.reach_rows + 1))
            as offset_rows
    from tracks_classed
    where tracks_classed.is_straddling
),

tracks_near_chunk_ends as (
    -- the rows such windows can reach: within two windows of a chunk's end
    select
        tracks_reached.vehicle_key,
        tracks_reached.frame_id,
        tracks_reached.local_x,
        tracks_reached.local_y
    from tracks_reached
    cross join int_smoothing_kernel
    where
        tracks_reached.run_rows > int_smoothing_kernel.chunk_rows
        and (
            tracks_reached.chunk_place < 2 * int_smoothing_kernel.reach
            or tracks_reached.chunk_place
            >= int_smoothing_kernel.chunk_rows - 2 * int_smoothing_kernel.reach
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
                exp(-abs(tracks_straddling.offset_rows) / int_smoothing_kernel.delta)
                order by tracks_straddling.offset_rows
            )
        )
        / list_sum(
            list(
                exp(-abs(tracks_straddling.offset_rows) / int_smoothing_kernel.delta)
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
                exp(-abs(tracks_straddling.offset_rows) / int_smoothing_kernel.delta)
                order by tracks_straddling.offset_rows
            )
        )
        / list_sum(
            list(
                exp(-abs(tracks_straddling.offset_rows) / int_smoothing_kernel.delta)
                order by tracks_straddling.offset_rows
            )
        ) as local_y,
        tracks_straddling.local_x as local_x_raw,
        tracks_straddling.local_y as local_y_raw,
        tracks_straddling.lane_id,
        tracks_straddling.v_length,
        tracks_straddling.v_vel,
        tracks_straddling.v_width,
        tracks_straddling.preceding,
        tracks_straddling.following
    from tracks_straddling
    inner join tracks_near_chunk_ends as near
        on tracks_straddling.vehicle_key = near.vehicle_key
        and tracks_straddling.frame_id + tracks_straddling.offset_rows = near.frame_id
    cross join int_smoothing_kernel
    group by
        tracks_straddling.segment_key,
        tracks_straddling.vehicle_id,
        tracks_straddling.frame_id,
        tracks_straddling.local_x,
        tracks_straddling.local_y,
        tracks_straddling.lane_id,
        tracks_straddling.v_length,
        tracks_straddling.v_vel,
        tracks_straddling.v_width,
        tracks_straddling.preceding,
        tracks_straddling.following
),

rows_smoothed as (
    -- every row once: by the window sums, or (straddling a chunk's end) by the plain sum
    select * from summed_smoothed
    union all by name
    select * from straddling_smoothed
),

tracks_smoothed as (
    select
        segments_smoothed.segment,
        rows_smoothed.vehicle_id,
        rows_smoothed.frame_id,
        rows_smoothed.local_x,
        rows_smoothed.local_y,
        rows_smoothed.local_x_raw,
        rows_smoothed.local_y_raw,
        rows_smoothed.lane_id,
        rows_smoothed.v_length,
        rows_smoothed.v_vel,
        rows_smoothed.v_width,
        rows_smoothed.preceding,
        rows_smoothed.following
    from rows_smoothed
    inner join segments_smoothed
        on rows_smoothed.segment_key = segments_smoothed.segment_key
)

select * from tracks_smoothed
