-- int_slots: the neighbour slots 0-8 of every requested row (docs/selection.md §3, slots).
-- one row per (segment, vehicle_id, frame, slot); slot_vehicle_id 0 = empty slot.
-- 0 the vehicle itself; 1, 2 its preceding / following columns at t; 3, 4 the vehicle
-- in lane - 1 / lane + 1 at t with the smallest abs(local_y - its local_y), ties to
-- the smaller vehicle_id, no distance limit, lanes taken literally (7 is next to 6);
-- 5, 6 and 7, 8 the preceding / following columns of slot 3's and slot 4's vehicle.
-- Slots are independent: one vehicle may fill two of them. An id is kept as given
-- even when that vehicle has no row at t.
-- parameters: none
with

int_slot_requests as not materialized (
    select * from int_slot_requests
),

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

adjacent_sides as (
    select
        sides.slot,
        sides.lane_offset
    from (values (3, -1), (4, 1)) as sides (slot, lane_offset)
),

adjacent_nearest as (
    select
        int_slot_requests.segment,
        int_slot_requests.vehicle_id,
        int_slot_requests.frame,
        adjacent_sides.slot,
        arg_min(
            int_tracks_ordered.vehicle_id,
            {
                'gap_ft': abs(int_tracks_ordered.local_y - int_slot_requests.local_y),
                'vehicle_id': int_tracks_ordered.vehicle_id
            }
        ) as slot_vehicle_id
    from int_slot_requests
    cross join adjacent_sides
    inner join int_tracks_ordered
        on int_slot_requests.segment = int_tracks_ordered.segment
        and int_slot_requests.frame = int_tracks_ordered.frame_id
        and int_slot_requests.lane_id + adjacent_sides.lane_offset
        = int_tracks_ordered.lane_id
    group by all
),

adjacent_with_neighbours as (
    select
        adjacent_nearest.*,
        int_tracks_ordered.preceding,
        int_tracks_ordered.following
    from adjacent_nearest
    inner join int_tracks_ordered
        on adjacent_nearest.segment = int_tracks_ordered.segment
        and adjacent_nearest.slot_vehicle_id = int_tracks_ordered.vehicle_id
        and adjacent_nearest.frame = int_tracks_ordered.frame_id
),

slots_wide as (
    select
        int_slot_requests.segment,
        int_slot_requests.vehicle_id,
        int_slot_requests.frame,
        int_slot_requests.vehicle_id as slot_0,
        int_slot_requests.preceding as slot_1,
        int_slot_requests.following as slot_2,
        coalesce(left_lane.slot_vehicle_id, 0) as slot_3,
        coalesce(right_lane.slot_vehicle_id, 0) as slot_4,
        coalesce(left_lane.preceding, 0) as slot_5,
        coalesce(left_lane.following, 0) as slot_6,
        coalesce(right_lane.preceding, 0) as slot_7,
        coalesce(right_lane.following, 0) as slot_8
    from int_slot_requests
    left join adjacent_with_neighbours as left_lane
        on int_slot_requests.segment = left_lane.segment
        and int_slot_requests.vehicle_id = left_lane.vehicle_id
        and int_slot_requests.frame = left_lane.frame
        and left_lane.slot = 3
    left join adjacent_with_neighbours as right_lane
        on int_slot_requests.segment = right_lane.segment
        and int_slot_requests.vehicle_id = right_lane.vehicle_id
        and int_slot_requests.frame = right_lane.frame
        and right_lane.slot = 4
),

slots as (
    unpivot slots_wide
    on slot_0, slot_1, slot_2, slot_3, slot_4, slot_5, slot_6, slot_7, slot_8
    into name slot_name value slot_vehicle_id
),

slots_numbered as (
    select
        slots.segment,
        slots.vehicle_id,
        slots.frame,
        replace(slots.slot_name, 'slot_', '')::integer as slot,
        slots.slot_vehicle_id::integer as slot_vehicle_id
    from slots
)

select * from slots_numbered
