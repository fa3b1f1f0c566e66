-- stp_counts: what an STP build holds, for its manifest: samples, their split, the
-- candidates and why the rejected ones are not samples, empty slots and neighbour ids
-- missing at t.
-- one row.
-- samples_by_split and candidates_rejected are maps (split or reason -> count), empty
-- when there is none.
-- task: stp
-- materialised as: view
-- parameters: none
with

int_stp_samples as not materialized (
    select * from int_stp_samples
),

int_candidates as not materialized (
    select * from int_candidates
),

int_stp_candidates_judged as not materialized (
    select * from int_stp_candidates_judged
),

int_sample_splits as not materialized (
    select * from int_sample_splits
),

sample_counts as (
    select
        count(*)::bigint as samples,
        coalesce(sum(8 - int_stp_samples.n_neighbours), 0)::bigint as empty_slots
    from int_stp_samples
),

split_rows as (
    select
        int_sample_splits.split,
        count(*)::bigint as n
    from int_sample_splits
    group by int_sample_splits.split
),

split_counts as (
    select
        map_from_entries(
            coalesce(list((split_rows.split, split_rows.n) order by split_rows.split), [])
        ) as samples_by_split
    from split_rows
),

rejected_counts_rows as (
    select
        int_stp_candidates_judged.reject_reason,
        count(*)::bigint as n
    from int_stp_candidates_judged
    where not int_stp_candidates_judged.is_sample
    group by int_stp_candidates_judged.reject_reason
),

rejected_counts as (
    select
        map_from_entries(
            coalesce(
                list(
                    (rejected_counts_rows.reject_reason, rejected_counts_rows.n)
                    order by rejected_counts_rows.reject_reason
                ),
                []
            )
        ) as candidates_rejected
    from rejected_counts_rows
)

select
    sample_counts.samples,
    split_counts.samples_by_split,
    (select count(*)::bigint from int_candidates) as candidates,
    rejected_counts.candidates_rejected,
    sample_counts.empty_slots,
    (
        select coalesce(sum(int_stp_candidates_judged.n_neighbours_missing_at_t), 0)::bigint
        from int_stp_candidates_judged
    ) as neighbour_ids_missing_at_t
from sample_counts
cross join split_counts
cross join rejected_counts
