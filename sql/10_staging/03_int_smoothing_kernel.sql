-- int_smoothing_kernel: the position smoothing a build applies, and the sizes of its
-- kernel, so that int_tracks_smoothed binds no parameter (and inspect.duckdb can keep it
-- as its SQL rather than a copy of every row).
-- one row.
-- smoothing is $smoothing ('none' or 'sema'); for 'sema' (Thiemann, Treiber & Kesting
-- 2008) with time constant T = $smoothing_window_s: delta = T / 0.1 s (rows, NGSIM's
-- frame time), reach = round(3 delta) rows each side (halves away from zero), ratio =
-- exp(-1 / delta), the weight of a row one frame away; chunk_rows, the length of the
-- stretches of a long run whose weights int_tracks_smoothed scales alike (more than four
-- windows, and at most e^500 apart, so that no weighted step overflows).
-- task: stp, mtp, cslstm
-- parameters: $smoothing, $smoothing_window_s
select
    kernel_size.*,
    exp(-1 / kernel_size.delta) as ratio,
    greatest(4 * kernel_size.reach + 4, floor(500 * kernel_size.delta)::integer) as chunk_rows
from (
    select
        $smoothing::varchar as smoothing,
        $smoothing_window_s::double as smoothing_window_s,
        $smoothing_window_s / 0.1 as delta,
        round(3 * $smoothing_window_s / 0.1)::integer as reach
) as kernel_size
