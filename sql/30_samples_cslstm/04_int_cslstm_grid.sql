-- int_cslstm_grid: the occupied cells of the 39-cell neighbour grid of every kept row
-- (docs/cslstm.md §4), as two lists in ascending cell order: occupied_cells (1-39) and
-- occupied_ids (the vehicle in each), and the grid's size n_cells; the shard mart spreads
-- them into the n_cells cells (0 = empty), so no table holds the mostly empty grid.
-- one row per kept (ds_id, vehicle_id, frame).
-- For the row of v at t in lane L at y0, every other row of the recording at t in lane
-- L - 1, L, L + 1 with dy = y - y0 (FLOAT) and |dy| < $cslstm_grid_reach_ft (and dy <> 0 in
-- lane L) falls in cell lane_base + round((dy + reach) / $cslstm_grid_cell_ft), lane_base
-- 1, 1 + cells_per_lane, 1 + 2 * cells_per_lane ($cslstm_grid_cells_per_lane, computed once
-- in BuildParams); round is half away from zero on the FLOAT quotient (DuckDB's
-- round(FLOAT) is). Several vehicles in a cell: the largest id wins.
-- Candidates come from three windows over the rows of one frame, ordered by a lane key
-- (lane * 1,000,000 ft + y): the rows of one lane within the reach plus a 1 ft margin. The
-- exact FLOAT test is applied to them afterwards (the margin only covers the key's double
-- rounding). No pair table and no grouping: the windows share one sort.
-- task: cslstm
-- parameters: $cslstm_grid_reach_ft, $cslstm_grid_cell_ft, $cslstm_grid_cells_per_lane
with

int_cslstm_kept as not materialized (
    select * from int_cslstm_kept
),

settings as (
    select
        $cslstm_grid_reach_ft::float as reach,
        $cslstm_grid_cell_ft::float as cell_ft,
        $cslstm_grid_cells_per_lane::integer as cells_per_lane,
        -- the window bounds on the lane key (a column: sqlfluff parses no expression there)
        ($cslstm_grid_reach_ft + 1) as near_offset_ft,
        (1000000 - $cslstm_grid_reach_ft - 1) as lane_near_offset_ft,
        (1000000 + $cslstm_grid_reach_ft + 1) as lane_far_offset_ft
),

-- Lanes lie 1,000,000 ft apart on the lane key (the window bounds above say so too):
-- further than any recording is long, so that a window never reaches two lanes over.
lane_key as (
    select
        case
            when coalesce(max(int_cslstm_kept.local_y) - min(int_cslstm_kept.local_y), 0)
                + 2 * ($cslstm_grid_reach_ft + 1) < 1000000
                then 1000000.0
            else error(
                    'int_cslstm_grid: local_y spans more than 1,000,000 ft less twice'
                    || ' cslstm_grid_reach_ft + 1 in one build; the lane key cannot hold it'
                )
        end as lane_spacing
    from int_cslstm_kept
),

rows_keyed as (
    select
        int_cslstm_kept.ds_id,
        int_cslstm_kept.vehicle_id,
        int_cslstm_kept.frame,
        int_cslstm_kept.local_y,
        int_cslstm_kept.is_kept,
        int_cslstm_kept.lane * lane_key.lane_spacing + int_cslstm_kept.local_y as lane_key,
        settings.near_offset_ft,
        settings.lane_near_offset_ft,
        settings.lane_far_offset_ft
    from int_cslstm_kept
    cross join lane_key
    cross join settings
),

candidates as (
    select
        rows_keyed.ds_id,
        rows_keyed.vehicle_id,
        rows_keyed.frame,
        rows_keyed.local_y,
        rows_keyed.is_kept,
        list(rows_keyed.vehicle_id) over left_lane as left_ids,
        list(rows_keyed.local_y) over left_lane as left_ys,
        list(rows_keyed.vehicle_id) over own_lane as own_ids,
        list(rows_keyed.local_y) over own_lane as own_ys,
        list(rows_keyed.vehicle_id) over right_lane as right_ids,
        list(rows_keyed.local_y) over right_lane as right_ys
    from rows_keyed
    window
        left_lane as (
            partition by rows_keyed.ds_id, rows_keyed.frame order by rows_keyed.lane_key
            range between rows_keyed.lane_far_offset_ft preceding
            and rows_keyed.lane_near_offset_ft preceding
        ),
        own_lane as (
            partition by rows_keyed.ds_id, rows_keyed.frame order by rows_keyed.lane_key
            range between rows_keyed.near_offset_ft preceding
            and rows_keyed.near_offset_ft following
        ),
        right_lane as (
            partition by rows_keyed.ds_id, rows_keyed.frame order by rows_keyed.lane_key
            range between rows_keyed.lane_near_offset_ft following
            and rows_keyed.lane_far_offset_ft following
        )
),

-- Every neighbour in the reach as one number, cell * 2^32 + (2^31 - 1 - id): sorted
-- ascending, cells come in order and within a cell the largest id first. The lambdas take
-- one argument, the position i in the lists (sqlfluff parses no two-argument lambda).
cell_codes as (
    select
        candidates.ds_id,
        candidates.vehicle_id,
        candidates.frame,
        list_sort(list_filter(
            list_concat(
                list_transform(
                    range(1, len(candidates.left_ys) + 1),
                    lambda i: case
                        when abs(candidates.left_ys[i] - candidates.local_y) < settings.reach
                            then (1 + round(
                                (candidates.left_ys[i] - candidates.local_y + settings.reach)
                                / settings.cell_ft
                            ))::bigint * 4294967296 + (2147483647 - candidates.left_ids[i])
                    end
                ),
                list_transform(
                    range(1, len(candidates.own_ys) + 1),
                    lambda i: case
                        when abs(candidates.own_ys[i] - candidates.local_y) < settings.reach
                            and candidates.own_ys[i] - candidates.local_y <> 0
                            then (1 + settings.cells_per_lane + round(
                                (candidates.own_ys[i] - candidates.local_y + settings.reach)
                                / settings.cell_ft
                            ))::bigint * 4294967296 + (2147483647 - candidates.own_ids[i])
                    end
                ),
                list_transform(
                    range(1, len(candidates.right_ys) + 1),
                    lambda i: case
                        when abs(candidates.right_ys[i] - candidates.local_y) < settings.reach
                            then (1 + 2 * settings.cells_per_lane + round(
                                (candidates.right_ys[i] - candidates.local_y + settings.reach)
                                / settings.cell_ft
                            ))::bigint * 4294967296 + (2147483647 - candidates.right_ids[i])
                    end
                )
            ),
            lambda code: code is not null
        )) as codes
    from candidates
    cross join settings
    where candidates.is_kept
),

winners as (
    select
        cell_codes.ds_id,
        cell_codes.vehicle_id,
        cell_codes.frame,
        -- the first code of each cell: its largest id
        list_select(
            cell_codes.codes,
            list_filter(
                range(1, len(cell_codes.codes) + 1),
                lambda i: i = 1
                or cell_codes.codes[i] // 4294967296 <> cell_codes.codes[i - 1] // 4294967296
            )
        ) as codes
    from cell_codes
),

grids as (
    select
        winners.ds_id,
        winners.vehicle_id,
        winners.frame,
        list_transform(winners.codes, lambda code: (code // 4294967296)::integer)
            as occupied_cells,
        list_transform(winners.codes, lambda code: (2147483647 - code % 4294967296)::integer)
            as occupied_ids,
        len(winners.codes)::tinyint as n_occupied,
        3 * settings.cells_per_lane as n_cells
    from winners
    cross join settings
)

select * from grids
