-- int_quality_accelerations: the distribution of one recording's position-derived
-- accelerations (int_quality_rows.accel_fps2, in m/s^2), as a histogram for the plot of
-- `ngsim quality --plot`.
-- one row per (segment, positions, accel_bin): the interior rows whose acceleration x
-- 0.3048 lies in [accel_bin x 0.05, (accel_bin + 1) x 0.05) m/s^2 (0.05: the picture's
-- resolution, not a rule).
-- A view: computed when the plot reads it, so that a build does not pay for it.
-- materialised as: view
-- task: stp, mtp, cslstm
-- parameters: none
with

int_quality_rows as not materialized (
    select * from int_quality_rows
),

binned as (
    select
        int_quality_rows.segment,
        int_quality_rows.positions,
        floor(int_quality_rows.accel_fps2 * 0.3048 / 0.05)::bigint as accel_bin,
        count(*) as rows
    from int_quality_rows
    where int_quality_rows.is_interior
    group by all
)

select
    binned.*,
    binned.accel_bin * 0.05 as accel_mps2_low
from binned
order by binned.segment, binned.positions, binned.accel_bin
