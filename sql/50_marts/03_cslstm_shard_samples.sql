-- cslstm_shard_samples: one row per kept row of the protocol, as its shards hold it: the
-- `.mat` traj row (§7) with the split; rows ordered by (ds_id, vehicle_id, frame). The grid
-- holds the id in each of its cells, 0 where int_cslstm_grid lists none.
-- one row per (ds_id, vehicle_id, frame).
-- A view: the shard writer reads it once, the build keeps its parts as tables.
-- task: cslstm
-- materialised as: view
-- parameters: none
with

int_cslstm_rows as not materialized (
    select * from int_cslstm_rows
),

int_cslstm_labels as not materialized (
    select * from int_cslstm_labels
),

int_cslstm_grid as not materialized (
    select * from int_cslstm_grid
),

grids_masked as (
    select
        int_cslstm_grid.*,
        -- bit c set when cell c is occupied
        coalesce(
            list_sum(
                list_transform(int_cslstm_grid.occupied_cells, lambda cell: 1::bigint << cell)
            ),
            0
        )::bigint as occupied_mask
    from int_cslstm_grid
),

int_cslstm_vehicle_splits as not materialized (
    select * from int_cslstm_vehicle_splits
),

shard_rows as (
    select
        ---------- keys
        grids_masked.ds_id::tinyint as ds_id,
        grids_masked.vehicle_id::integer as vehicle_id,
        grids_masked.frame::integer as frame,
        ---------- the row, ft, single precision
        int_cslstm_rows.local_x,
        int_cslstm_rows.local_y,
        int_cslstm_rows.lane::tinyint as lane_id,
        ---------- labels and neighbours
        int_cslstm_labels.lat_maneuver,
        int_cslstm_labels.lon_maneuver,
        -- cell c holds the id at position (occupied cells before c) + 1, counted in a
        -- bit mask of the occupied cells (a lookup per cell would cost twice as much)
        list_transform(
            range(1, grids_masked.n_cells + 1),
            lambda cell: case
                when (grids_masked.occupied_mask >> cell) & 1 = 1
                    then grids_masked.occupied_ids[
                            bit_count(grids_masked.occupied_mask & ((1::bigint << cell) - 1)) + 1
                        ]
                else 0
            end
        ) as grid,
        int_cslstm_vehicle_splits.split
    from grids_masked
    inner join int_cslstm_rows
        on grids_masked.ds_id = int_cslstm_rows.ds_id
        and grids_masked.vehicle_id = int_cslstm_rows.vehicle_id
        and grids_masked.frame = int_cslstm_rows.frame
    inner join int_cslstm_labels
        on grids_masked.ds_id = int_cslstm_labels.ds_id
        and grids_masked.vehicle_id = int_cslstm_labels.vehicle_id
        and grids_masked.frame = int_cslstm_labels.frame
    inner join int_cslstm_vehicle_splits
        on grids_masked.ds_id = int_cslstm_vehicle_splits.ds_id
        and grids_masked.vehicle_id = int_cslstm_vehicle_splits.vehicle_id
)

select * from shard_rows
order by shard_rows.ds_id, shard_rows.vehicle_id, shard_rows.frame
