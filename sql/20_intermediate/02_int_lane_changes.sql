-- int_lane_changes: every lane change, as docs/selection.md §2 defines it.
-- one row per (segment, vehicle_id, lane_change_number).
-- A lane change is a row whose lane_id differs from the previous row's, ordering the
-- vehicle's rows by frame_id whatever the gap between them. Its frame (lc_frame) is
-- the last frame in the origin lane: the previous row's. Lane 1 is the leftmost, so a
-- smaller new lane id is a change to the left.
-- parameters: none
with

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

lane_changes as (
    select
        int_tracks_ordered.segment,
        int_tracks_ordered.vehicle_id,
        row_number() over (
            partition by int_tracks_ordered.segment, int_tracks_ordered.vehicle_id
            order by int_tracks_ordered.frame_id
        ) as lane_change_number,
        int_tracks_ordered.previous_frame_id as lc_frame,
        int_tracks_ordered.frame_id as first_frame_in_new_lane,
        int_tracks_ordered.previous_lane_id as from_lane_id,
        int_tracks_ordered.lane_id as to_lane_id,
        case
            when int_tracks_ordered.lane_id < int_tracks_ordered.previous_lane_id
                then 'left'
            else 'right'
        end as lc_direction,
        int_tracks_ordered.previous_local_x as lc_local_x,
        int_tracks_ordered.previous_local_y as lc_local_y
    from int_tracks_ordered
    where int_tracks_ordered.lane_id <> int_tracks_ordered.previous_lane_id
)

select * from lane_changes
