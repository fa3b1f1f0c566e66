-- int_slots: the neighbour slots 0-8 of every candidate (SPEC §3, Neighbour slots).
-- one row per (segment, target_id, frame, slot); vehicle_id 0 = empty slot.
-- 0 the target; 1, 2 its preceding / following columns at t; 3, 4 the vehicle in lane
-- - 1 / lane + 1 at t with the smallest abs(local_y - target's local_y), ties to the
-- smaller vehicle_id, no distance limit, lanes taken literally (7 is next to 6);
-- 5, 6 and 7, 8 the preceding / following columns of slot 3's and slot 4's vehicle.
-- Slots are independent: one vehicle may fill two of them. An id is kept as given
-- even when that vehicle has no row at t.
-- Only candidates with a target row at t have slots.
-- parameters: none
with

int_candidates as (
    select * from int_candidates
),

int_tracks_ordered as (
    select * from int_tracks_ordered
),

candidates_with_row as (
    select int_candidates.*
    from int_candidates
    where int_candidates.has_target_row
),

adjacent_nearest as (
    select
        candidates_with_row.segment,
        candidates_with_row.target_id,
        candidates_with_row.frame,
        case
            when int_tracks_ordered.lane_id < candidates_with_row.lane_id then 3
            else 4
        end as slot,
        arg_min(
            int_tracks_ordered.vehicle_id,
            {
                'gap_ft': abs(int_tracks_ordered.local_y - candidates_with_row.local_y),
                'vehicle_id': int_tracks_ordered.vehicle_id
            }
        ) as vehicle_id
    from candidates_with_row
    inner join int_tracks_ordered
        on candidates_with_row.segment = int_tracks_ordered.segment
        and candidates_with_row.frame = int_tracks_ordered.frame_id
        and int_tracks_ordered.lane_id in (
            candidates_with_row.lane_id - 1, candidates_with_row.lane_id + 1
        )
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
        and adjacent_nearest.vehicle_id = int_tracks_ordered.vehicle_id
        and adjacent_nearest.frame = int_tracks_ordered.frame_id
),

slots_wide as (
    select
        candidates_with_row.segment,
        candidates_with_row.target_id,
        candidates_with_row.frame,
        candidates_with_row.target_id as slot_0,
        candidates_with_row.preceding as slot_1,
        candidates_with_row.following as slot_2,
        coalesce(left_lane.vehicle_id, 0) as slot_3,
        coalesce(right_lane.vehicle_id, 0) as slot_4,
        coalesce(left_lane.preceding, 0) as slot_5,
        coalesce(left_lane.following, 0) as slot_6,
        coalesce(right_lane.preceding, 0) as slot_7,
        coalesce(right_lane.following, 0) as slot_8
    from candidates_with_row
    left join adjacent_with_neighbours as left_lane
        on candidates_with_row.segment = left_lane.segment
        and candidates_with_row.target_id = left_lane.target_id
        and candidates_with_row.frame = left_lane.frame
        and left_lane.slot = 3
    left join adjacent_with_neighbours as right_lane
        on candidates_with_row.segment = right_lane.segment
        and candidates_with_row.target_id = right_lane.target_id
        and candidates_with_row.frame = right_lane.frame
        and right_lane.slot = 4
),

slots as (
    unpivot slots_wide
    on slot_0, slot_1, slot_2, slot_3, slot_4, slot_5, slot_6, slot_7, slot_8
    into name slot_name value vehicle_id
),

slots_numbered as (
    select
        slots.segment,
        slots.target_id,
        slots.frame,
        replace(slots.slot_name, 'slot_', '')::integer as slot,
        slots.vehicle_id::integer as vehicle_id
    from slots
)

select * from slots_numbered
