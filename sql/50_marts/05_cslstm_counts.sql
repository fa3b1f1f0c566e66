-- cslstm_counts: what the build holds, per recording and split: rows, vehicles, kept rows
-- (samples), rows dropped by reason, label counts and grid occupancy.
-- one row per (ds_id, split).
-- task: cslstm
-- parameters: none
with

stg_cslstm_segments as not materialized (
    select * from stg_cslstm_segments
),

int_cslstm_kept as not materialized (
    select * from int_cslstm_kept
),

int_cslstm_labels as not materialized (
    select * from int_cslstm_labels
),

int_cslstm_grid as not materialized (
    select * from int_cslstm_grid
),

int_cslstm_vehicle_splits as not materialized (
    select * from int_cslstm_vehicle_splits
),

rows_counted as (
    select
        int_cslstm_vehicle_splits.ds_id,
        int_cslstm_vehicle_splits.split,
        count(*) as n_rows,
        count(distinct int_cslstm_kept.vehicle_id) as n_vehicles,
        count(*) filter (where int_cslstm_kept.is_kept) as n_samples,
        count(*) filter (where int_cslstm_kept.drop_reason = 'track_too_short')
            as dropped_track_too_short,
        count(*) filter (where int_cslstm_kept.drop_reason = 'history_too_short')
            as dropped_history_too_short,
        count(*) filter (where int_cslstm_kept.drop_reason = 'future_too_short')
            as dropped_future_too_short,
        count(*) filter (where int_cslstm_kept.is_kept and int_cslstm_labels.lat_maneuver = 1)
            as lat_keep,
        count(*) filter (where int_cslstm_kept.is_kept and int_cslstm_labels.lat_maneuver = 2)
            as lat_left,
        count(*) filter (where int_cslstm_kept.is_kept and int_cslstm_labels.lat_maneuver = 3)
            as lat_right,
        count(*) filter (where int_cslstm_kept.is_kept and int_cslstm_labels.lon_maneuver = 1)
            as lon_normal,
        count(*) filter (where int_cslstm_kept.is_kept and int_cslstm_labels.lon_maneuver = 2)
            as lon_braking
    from int_cslstm_kept
    inner join int_cslstm_labels
        on int_cslstm_kept.ds_id = int_cslstm_labels.ds_id
        and int_cslstm_kept.vehicle_id = int_cslstm_labels.vehicle_id
        and int_cslstm_kept.frame = int_cslstm_labels.frame
    inner join int_cslstm_vehicle_splits
        on int_cslstm_kept.ds_id = int_cslstm_vehicle_splits.ds_id
        and int_cslstm_kept.vehicle_id = int_cslstm_vehicle_splits.vehicle_id
    group by all
),

occupancy as (
    select
        int_cslstm_grid.ds_id,
        int_cslstm_vehicle_splits.split,
        coalesce(sum(int_cslstm_grid.n_occupied), 0) as occupied_cells,
        count(*) filter (where int_cslstm_grid.n_occupied = 0) as samples_without_neighbours
    from int_cslstm_grid
    inner join int_cslstm_vehicle_splits
        on int_cslstm_grid.ds_id = int_cslstm_vehicle_splits.ds_id
        and int_cslstm_grid.vehicle_id = int_cslstm_vehicle_splits.vehicle_id
    group by all
)

select
    stg_cslstm_segments.segment,
    rows_counted.*,
    coalesce(occupancy.occupied_cells, 0) as occupied_cells,
    coalesce(occupancy.samples_without_neighbours, 0) as samples_without_neighbours
from rows_counted
inner join stg_cslstm_segments on rows_counted.ds_id = stg_cslstm_segments.ds_id
left join occupancy
    on rows_counted.ds_id = occupancy.ds_id
    and rows_counted.split = occupancy.split
order by rows_counted.ds_id, rows_counted.split
