-- int_cslstm_grid: the 39 neighbour cells of every kept row (protocol §4).
-- one row per kept (ds_id, vehicle_id, frame).
-- For the row of v at t in lane L at y0, every other row of the recording at t in lane
-- L - 1, L, L + 1 with dy = y - y0 (FLOAT) and |dy| < $cslstm_grid_reach_ft (and dy <> 0 in
-- lane L) falls in cell lane_base + round((dy + reach) / $cslstm_grid_cell_ft), lane_base
-- 1, 1 + cells_per_lane, 1 + 2 * cells_per_lane; round is half away from zero on the FLOAT
-- quotient (DuckDB's round(FLOAT) is). Several vehicles in a cell: the largest id wins.
-- Candidates are found by an equality join on (ds_id, frame, lane, y bucket) with buckets
-- of width floor(reach) + 2 ft of floor(y): a neighbour within the reach is in the bucket
-- of v or in one beside it; the exact float test is applied afterwards.
-- task: cslstm
-- parameters: $cslstm_grid_reach_ft, $cslstm_grid_cell_ft
with

int_cslstm_rows as (
    select * from int_cslstm_rows
),

int_cslstm_kept as (
    select * from int_cslstm_kept
),

settings as (
    select
        $cslstm_grid_reach_ft::float as reach,
        $cslstm_grid_cell_ft::float as cell_ft,
        (round(2 * $cslstm_grid_reach_ft / $cslstm_grid_cell_ft) + 1)::integer as cells_per_lane,
        (floor($cslstm_grid_reach_ft) + 2)::double as bucket_ft
),

rows_bucketed as (
    select
        int_cslstm_rows.ds_id,
        int_cslstm_rows.vehicle_id,
        int_cslstm_rows.frame,
        int_cslstm_rows.lane,
        int_cslstm_rows.y,
        floor(floor(int_cslstm_rows.y) / settings.bucket_ft)::integer as bucket
    from int_cslstm_rows
    cross join settings
),

kept_rows as (
    select
        int_cslstm_kept.ds_id,
        int_cslstm_kept.vehicle_id,
        int_cslstm_kept.frame,
        int_cslstm_kept.lane,
        int_cslstm_kept.y,
        floor(floor(int_cslstm_kept.y) / settings.bucket_ft)::integer as bucket,
        -- a one-column key for the joins and groupings below (not part of the output)
        row_number() over () as kept_key
    from int_cslstm_kept
    cross join settings
    where int_cslstm_kept.is_kept
),

offsets as (
    select lane_offsets.lane_offset, bucket_offsets.bucket_offset
    from (select unnest([-1, 0, 1]) as lane_offset) as lane_offsets
    cross join (select unnest([-1, 0, 1]) as bucket_offset) as bucket_offsets
),

probes as (
    select
        kept_rows.*,
        offsets.lane_offset,
        kept_rows.lane + offsets.lane_offset as probe_lane,
        kept_rows.bucket + offsets.bucket_offset as probe_bucket
    from kept_rows
    cross join offsets
),

neighbours as (
    select
        probes.kept_key,
        probes.lane_offset,
        others.vehicle_id as neighbour_id,
        others.y - probes.y as dy
    from probes
    inner join rows_bucketed as others
        on probes.ds_id = others.ds_id
        and probes.frame = others.frame
        and probes.probe_lane = others.lane
        and probes.probe_bucket = others.bucket
),

cells as (
    select
        neighbours.kept_key,
        ((neighbours.lane_offset + 1) * settings.cells_per_lane + 1
        + round((neighbours.dy + settings.reach) / settings.cell_ft))::integer as cell,
        max(neighbours.neighbour_id) as neighbour_id
    from neighbours
    cross join settings
    where abs(neighbours.dy) < settings.reach
        and (neighbours.lane_offset <> 0 or neighbours.dy <> 0)
    group by all
),

cell_lists as (
    select
        cells.kept_key,
        -- unordered: the grid looks cells up by position, so no sort is needed
        list(cells.cell) as occupied_cells,
        list(cells.neighbour_id) as occupied_ids
    from cells
    group by all
),

grids as (
    select
        kept_rows.ds_id,
        kept_rows.vehicle_id,
        kept_rows.frame,
        list_transform(
            range(1, 3 * settings.cells_per_lane + 1),
            lambda c: coalesce(
                cell_lists.occupied_ids[list_position(cell_lists.occupied_cells, c)], 0
            )::integer
        ) as grid,
        coalesce(len(cell_lists.occupied_cells), 0)::tinyint as n_occupied
    from kept_rows
    cross join settings
    left join cell_lists on kept_rows.kept_key = cell_lists.kept_key
)

select * from grids
