-- int_mtp_track_rows: the rows of the built segments, numbered, with what the MTP
-- arrays read from them (docs/mtp.md, Arrays).
-- one row per (segment, vehicle_id, frame); track_row = 0, 1, 2, ... in
-- (segment, vehicle_id, frame) order.
-- Within a run of consecutive frames the k-th row before a row is frame t - k, so the
-- frames t - $history_frames .. t + $future_frames of a vehicle that has every one of
-- them are the rows track_row - $history_frames .. track_row + $future_frames: the
-- shard writer gathers histories and futures from these rows by index.
-- slot_1 .. slot_8: the vehicles in the row's neighbour slots 1-8 (int_slots, 0 =
-- empty); null at frames whose slots the task does not need.
-- task: mtp
-- inspected as: view
-- parameters: none
with

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

int_slots as not materialized (
    select * from int_slots
),

slots_wide as (
    select
        int_slots.segment,
        int_slots.vehicle_id,
        int_slots.frame,
        max(int_slots.slot_vehicle_id) filter (where int_slots.slot = 1) as slot_1,
        max(int_slots.slot_vehicle_id) filter (where int_slots.slot = 2) as slot_2,
        max(int_slots.slot_vehicle_id) filter (where int_slots.slot = 3) as slot_3,
        max(int_slots.slot_vehicle_id) filter (where int_slots.slot = 4) as slot_4,
        max(int_slots.slot_vehicle_id) filter (where int_slots.slot = 5) as slot_5,
        max(int_slots.slot_vehicle_id) filter (where int_slots.slot = 6) as slot_6,
        max(int_slots.slot_vehicle_id) filter (where int_slots.slot = 7) as slot_7,
        max(int_slots.slot_vehicle_id) filter (where int_slots.slot = 8) as slot_8
    from int_slots
    group by all
),

track_rows as (
    select
        row_number() over (
            order by
                int_tracks_ordered.segment,
                int_tracks_ordered.vehicle_id,
                int_tracks_ordered.frame_id
        ) - 1 as track_row,
        int_tracks_ordered.segment,
        int_tracks_ordered.vehicle_id,
        int_tracks_ordered.frame_id as frame,
        int_tracks_ordered.lane_id,
        int_tracks_ordered.local_x,
        int_tracks_ordered.local_y,
        int_tracks_ordered.v_length,
        int_tracks_ordered.v_width,
        slots_wide.slot_1,
        slots_wide.slot_2,
        slots_wide.slot_3,
        slots_wide.slot_4,
        slots_wide.slot_5,
        slots_wide.slot_6,
        slots_wide.slot_7,
        slots_wide.slot_8
    from int_tracks_ordered
    left join slots_wide
        on int_tracks_ordered.segment = slots_wide.segment
        and int_tracks_ordered.vehicle_id = slots_wide.vehicle_id
        and int_tracks_ordered.frame_id = slots_wide.frame
)

select * from track_rows
