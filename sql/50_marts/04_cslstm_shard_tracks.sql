-- cslstm_shard_tracks: the split's tracks (§6): every row of every vehicle of a split,
-- before the kept filter, as frames, x and y lists in frame order.
-- one row per (split, ds_id, vehicle_id); rows ordered by (split, ds_id, vehicle_id).
-- A view: the writer reads it once into the build's tracks files.
-- task: cslstm
-- materialised as: view
-- parameters: none
with

int_cslstm_rows as not materialized (
    select * from int_cslstm_rows
),

int_cslstm_vehicle_splits as not materialized (
    select * from int_cslstm_vehicle_splits
),

track_lists as (
    select
        int_cslstm_vehicle_splits.split,
        int_cslstm_rows.ds_id::tinyint as ds_id,
        int_cslstm_rows.vehicle_id::integer as vehicle_id,
        list(int_cslstm_rows.frame::integer order by int_cslstm_rows.frame) as frames,
        list(int_cslstm_rows.local_x order by int_cslstm_rows.frame) as x,
        list(int_cslstm_rows.local_y order by int_cslstm_rows.frame) as y
    from int_cslstm_rows
    inner join int_cslstm_vehicle_splits
        on int_cslstm_rows.ds_id = int_cslstm_vehicle_splits.ds_id
        and int_cslstm_rows.vehicle_id = int_cslstm_vehicle_splits.vehicle_id
    group by all
)

select * from track_lists
order by track_lists.split, track_lists.ds_id, track_lists.vehicle_id
