-- cslstm_shard_samples: one row per kept row of the protocol, as its shards hold it: the
-- `.mat` traj row (§7) with the split; rows ordered by (ds_id, vehicle_id, frame).
-- one row per (ds_id, vehicle_id, frame).
-- A view: the shard writer reads it once, the build keeps its parts as tables.
-- task: cslstm
-- materialised as: view
-- parameters: none
with

int_cslstm_rows as (
    select * from int_cslstm_rows
),

int_cslstm_labels as (
    select * from int_cslstm_labels
),

int_cslstm_grid as (
    select * from int_cslstm_grid
),

int_cslstm_vehicle_splits as (
    select * from int_cslstm_vehicle_splits
),

shard_rows as (
    select
        ---------- keys
        int_cslstm_grid.ds_id::tinyint as ds_id,
        int_cslstm_grid.vehicle_id::integer as vehicle_id,
        int_cslstm_grid.frame::integer as frame,
        ---------- the row, ft, single precision
        int_cslstm_rows.x as local_x,
        int_cslstm_rows.y as local_y,
        int_cslstm_rows.lane::tinyint as lane_id,
        ---------- labels and neighbours
        int_cslstm_labels.lat_maneuver,
        int_cslstm_labels.lon_maneuver,
        int_cslstm_grid.grid,
        int_cslstm_vehicle_splits.split
    from int_cslstm_grid
    inner join int_cslstm_rows
        on int_cslstm_grid.ds_id = int_cslstm_rows.ds_id
        and int_cslstm_grid.vehicle_id = int_cslstm_rows.vehicle_id
        and int_cslstm_grid.frame = int_cslstm_rows.frame
    inner join int_cslstm_labels
        on int_cslstm_grid.ds_id = int_cslstm_labels.ds_id
        and int_cslstm_grid.vehicle_id = int_cslstm_labels.vehicle_id
        and int_cslstm_grid.frame = int_cslstm_labels.frame
    inner join int_cslstm_vehicle_splits
        on int_cslstm_grid.ds_id = int_cslstm_vehicle_splits.ds_id
        and int_cslstm_grid.vehicle_id = int_cslstm_vehicle_splits.vehicle_id
)

select * from shard_rows
order by shard_rows.ds_id, shard_rows.vehicle_id, shard_rows.frame
