-- int_split_sizes: how many samples go to validation and test (docs/selection.md §3, Split).
-- one row.
-- $val_size / $test_size below 1 are fractions of the samples (rounded half up),
-- else counts. A validation count of half the samples or more falls back to the
-- paper's share, $fallback_val_fraction (10,000 of 63,176). Test takes at most what
-- validation leaves.
-- parameters: $val_size, $test_size, $fallback_val_fraction
with

int_sample_anchors as not materialized (
    select * from int_sample_anchors
),

sample_count as (
    select count(*) as n_samples from int_sample_anchors
),

requested_sizes as (
    select
        sample_count.n_samples,
        $val_size >= 1 and $val_size >= sample_count.n_samples / 2 as is_val_fallback,
        case
            when $val_size < 1 then floor($val_size * sample_count.n_samples + 0.5)
            when $val_size >= sample_count.n_samples / 2
                then floor($fallback_val_fraction * sample_count.n_samples + 0.5)
            else $val_size
        end::bigint as n_val,
        case
            when $test_size < 1 then floor($test_size * sample_count.n_samples + 0.5)
            else $test_size
        end::bigint as n_test
    from sample_count
),

split_sizes as (
    select
        requested_sizes.n_samples,
        requested_sizes.is_val_fallback,
        requested_sizes.n_val,
        least(
            requested_sizes.n_test, requested_sizes.n_samples - requested_sizes.n_val
        ) as n_test
    from requested_sizes
)

select * from split_sizes
