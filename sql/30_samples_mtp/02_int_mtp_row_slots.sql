-- int_mtp_row_slots: the neighbour slots 1-8 of every row that has slots (int_slots),
-- each with the slot vehicle's row at the same frame t.
-- one row per (track_row, slot).
-- slot_row: the slot vehicle's track_row at t, null when the slot is empty or its
-- vehicle has no row at t; slot_has_history / slot_has_future: that vehicle has every
-- frame t - $history_frames .. t / t .. t + $future_frames.
-- task: mtp
-- parameters: $history_frames, $future_frames
with

int_slots as not materialized (
    select * from int_slots
),

int_mtp_track_rows as not materialized (
    select * from int_mtp_track_rows
),

row_slots as (
    select
        owners.track_row,
        int_slots.slot,
        int_slots.slot_vehicle_id,
        slot_rows.track_row as slot_row,
        coalesce(slot_rows.run_start_frame <= int_slots.frame - $history_frames, false)
            as slot_has_history,
        coalesce(slot_rows.run_end_frame >= int_slots.frame + $future_frames, false)
            as slot_has_future
    from int_slots
    inner join int_mtp_track_rows as owners
        on int_slots.segment = owners.segment
        and int_slots.vehicle_id = owners.vehicle_id
        and int_slots.frame = owners.frame
    left join int_mtp_track_rows as slot_rows
        on int_slots.segment = slot_rows.segment
        and int_slots.slot_vehicle_id = slot_rows.vehicle_id
        and int_slots.frame = slot_rows.frame
    where int_slots.slot > 0
)

select * from row_slots
