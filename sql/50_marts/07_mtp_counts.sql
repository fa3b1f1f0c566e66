-- mtp_counts: what an MTP build holds, for its manifest: samples, their split, ego
-- frames, targets and surrounding vehicles (kept, and beyond the cap), and why the ego
-- slots that are not targets are not.
-- one row.
-- samples_by_split and ego_slots_not_targets are maps (split or reason -> count),
-- empty when there is none.
-- task: mtp
-- materialised as: view
-- parameters: none
with

int_mtp_samples as not materialized (
    select * from int_mtp_samples
),

int_mtp_egos as not materialized (
    select * from int_mtp_egos
),

int_mtp_targets as not materialized (
    select * from int_mtp_targets
),

int_sample_splits as not materialized (
    select * from int_sample_splits
),

sample_counts as (
    select
        count(*)::bigint as samples,
        coalesce(sum(int_mtp_samples.n_targets), 0)::bigint as targets,
        coalesce(sum(int_mtp_samples.n_surrounding), 0)::bigint as surrounding,
        coalesce(sum(int_mtp_samples.surrounding_dropped), 0)::bigint as surrounding_dropped
    from int_mtp_samples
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

not_target_counts_rows as (
    select
        int_mtp_targets.not_target_reason,
        count(*)::bigint as n
    from int_mtp_targets
    where not int_mtp_targets.is_target
    group by int_mtp_targets.not_target_reason
),

not_target_counts as (
    select
        map_from_entries(
            coalesce(
                list(
                    (not_target_counts_rows.not_target_reason, not_target_counts_rows.n)
                    order by not_target_counts_rows.not_target_reason
                ),
                []
            )
        ) as ego_slots_not_targets
    from not_target_counts_rows
)

select
    sample_counts.samples,
    split_counts.samples_by_split,
    (select count(*)::bigint from int_mtp_egos) as ego_frames,
    sample_counts.targets,
    sample_counts.surrounding,
    sample_counts.surrounding_dropped,
    not_target_counts.ego_slots_not_targets
from sample_counts
cross join split_counts
cross join not_target_counts
