-- int_cslstm_vehicle_splits: the split of every vehicle of the protocol (§5).
-- one row per (ds_id, vehicle_id).
-- Per recording: top = max(vehicle_id) over all its rows, ul1 = round($cslstm_train_upto
-- * top), ul2 = round($cslstm_val_upto * top), the product in FLOAT and round half away from
-- zero (top 2,175: 0.7 * 2175 = 1522.5 in single, so ul1 = 1,523). train: id <= ul1,
-- val: ul1 < id <= ul2, test: id > ul2.
-- task: cslstm
-- parameters: $cslstm_train_upto, $cslstm_val_upto
with

int_cslstm_rows as not materialized (
    select * from int_cslstm_rows
),

vehicles as (
    select distinct
        int_cslstm_rows.ds_id,
        int_cslstm_rows.vehicle_id
    from int_cslstm_rows
),

bounds as (
    select
        vehicles.ds_id,
        max(vehicles.vehicle_id) as top_id,
        round($cslstm_train_upto::float * max(vehicles.vehicle_id)::float)::integer as ul1,
        round($cslstm_val_upto::float * max(vehicles.vehicle_id)::float)::integer as ul2
    from vehicles
    group by vehicles.ds_id
),

vehicle_splits as (
    select
        vehicles.ds_id,
        vehicles.vehicle_id,
        bounds.top_id,
        bounds.ul1,
        bounds.ul2,
        case
            when vehicles.vehicle_id <= bounds.ul1 then 'train'
            when vehicles.vehicle_id <= bounds.ul2 then 'val'
            else 'test'
        end as split
    from vehicles
    inner join bounds on vehicles.ds_id = bounds.ds_id
)

select * from vehicle_splits
