-- int_cslstm_kept: whether each row is a sample of the protocol, and why not (§6).
-- one row per (ds_id, vehicle_id, frame).
-- Kept: the track has more than $cslstm_history_rows rows, the frame of row
-- $cslstm_history_rows (0-based) is <= t and the last frame is > t + $cslstm_last_frame_margin.
-- Carries the row's lane and local_y, so that the grid reads kept rows without a join.
-- task: cslstm
-- parameters: $cslstm_history_rows, $cslstm_last_frame_margin
with

int_cslstm_rows as not materialized (
    select * from int_cslstm_rows
),

rows_judged as (
    select
        int_cslstm_rows.ds_id,
        int_cslstm_rows.vehicle_id,
        int_cslstm_rows.frame,
        int_cslstm_rows.lane,
        int_cslstm_rows.local_y,
        case
            when int_cslstm_rows.n_rows <= $cslstm_history_rows then 'track_too_short'
            when int_cslstm_rows.history_frame > int_cslstm_rows.frame then 'history_too_short'
            when int_cslstm_rows.last_frame <= int_cslstm_rows.frame + $cslstm_last_frame_margin
                then 'future_too_short'
        end as drop_reason
    from int_cslstm_rows
)

select
    rows_judged.*,
    rows_judged.drop_reason is null as is_kept
from rows_judged
