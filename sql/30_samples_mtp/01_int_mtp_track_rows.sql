-- int_mtp_track_rows: the rows of the built segments, numbered, with what the MTP
-- selection and arrays read from them (docs/mtp.md).
-- one row per (segment, vehicle_id, frame); track_row = 0, 1, 2, ... in
-- (segment, vehicle_id, frame) order.
-- Within a run of consecutive frames the k-th row before a row is frame t - k, so the
-- frames t - h .. t + f of a vehicle that has every one of them are the rows
-- track_row - h .. track_row + f: the shard writer gathers histories and futures from
-- these rows by index, and the MTP relations join on track_row (one integer) instead
-- of (segment, vehicle_id, frame).
-- task: mtp
-- inspected as: view
-- parameters: none
with

int_tracks_ordered as not materialized (
    select * from int_tracks_ordered
),

track_rows as (
    select
        (
            row_number() over (
                order by
                    int_tracks_ordered.segment,
                    int_tracks_ordered.vehicle_id,
                    int_tracks_ordered.frame_id
            ) - 1
        )::integer as track_row,
        int_tracks_ordered.segment,
        int_tracks_ordered.vehicle_id,
        int_tracks_ordered.frame_id as frame,
        int_tracks_ordered.lane_id,
        int_tracks_ordered.local_x,
        int_tracks_ordered.local_y,
        int_tracks_ordered.v_length,
        int_tracks_ordered.v_width,
        int_tracks_ordered.run_start_frame,
        int_tracks_ordered.run_end_frame
    from int_tracks_ordered
)

select * from track_rows
