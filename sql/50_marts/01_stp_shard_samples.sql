-- stp_shard_samples: the slots of every STP sample, each with the row of int_stp_track_rows
-- that its shard arrays are read from (docs/selection.md §5).
-- one row per (segment, target_id, frame, slot), slots 0-8; the sample's columns
-- (lc_frame, lc_direction, split, n_neighbours) on each of its slots.
-- vehicle_id 0 = empty slot, with null track_row and 0 lane_id, v_length, v_width;
-- otherwise track_row is the vehicle's row at t and lane_id, v_length, v_width its
-- values there. The arrays are not columns here: the shard writer
-- (ngsim_pipeline/stp_arrays.py) gathers them by index, hist from the rows
-- track_row - $history_frames .. track_row (every $history_step_frames-th), fut from
-- slot 0's rows track_row + $future_step_frames .. track_row + $future_frames, origin
-- from slot 0's row, positions minus the origin subtracted in DOUBLE and cast to FLOAT
-- once (int_stp_track_rows says why rows are frames). To see a sample's arrays, read
-- its shard row, or its slots' rows of int_stp_track_rows.
-- task: stp
-- parameters: none
with

int_stp_samples as not materialized (
    select * from int_stp_samples
),

int_slots as not materialized (
    select * from int_slots
),

int_stp_track_rows as not materialized (
    select * from int_stp_track_rows
),

sample_slots as (
    select
        ---------- the sample
        int_stp_samples.segment,
        int_stp_samples.target_id,
        int_stp_samples.frame,
        int_stp_samples.lc_frame,
        int_stp_samples.lc_direction,
        int_stp_samples.split,
        int_stp_samples.n_neighbours::tinyint as n_neighbours,
        ---------- the slot
        int_slots.slot::tinyint as slot,
        int_slots.slot_vehicle_id as vehicle_id,
        int_stp_track_rows.track_row,
        coalesce(int_stp_track_rows.lane_id, 0)::tinyint as lane_id,
        coalesce(int_stp_track_rows.v_length, 0)::float as v_length,
        coalesce(int_stp_track_rows.v_width, 0)::float as v_width
    from int_stp_samples
    inner join int_slots
        on int_stp_samples.segment = int_slots.segment
        and int_stp_samples.target_id = int_slots.vehicle_id
        and int_stp_samples.frame = int_slots.frame
    left join int_stp_track_rows
        on int_slots.slot_vehicle_id <> 0
        and int_slots.segment = int_stp_track_rows.segment
        and int_slots.slot_vehicle_id = int_stp_track_rows.vehicle_id
        and int_slots.frame = int_stp_track_rows.frame
)

select * from sample_slots
order by
    sample_slots.segment, sample_slots.target_id, sample_slots.frame, sample_slots.slot
