-- int_sample_splits: the split of every sample (docs/selection.md §3, Split), for either task.
-- one row per (segment, anchor_id, frame).
-- Reproducible without a random generator:
--   random:  validation = the n_val samples with the smallest
--            sha256('{seed}/{segment}/{anchor_id}/{frame}'), test = the next n_test;
--   vehicle: whole anchors (STP targets, MTP egos) in the order of
--            sha256('{seed}/{segment}/{anchor_id}') until at least n_val samples are
--            in validation, then the same for test.
-- The sizes come from int_split_sizes.
-- parameters: $split, $seed
with

int_sample_anchors as not materialized (
    select * from int_sample_anchors
),

int_split_sizes as not materialized (
    select * from int_split_sizes
),

samples_hashed as (
    select
        int_sample_anchors.*,
        sha256(
            $seed::varchar || '/' || int_sample_anchors.segment || '/'
            || int_sample_anchors.anchor_id::varchar || '/'
            || int_sample_anchors.frame::varchar
        ) as sample_hash,
        sha256(
            $seed::varchar || '/' || int_sample_anchors.segment || '/'
            || int_sample_anchors.anchor_id::varchar
        ) as anchor_hash
    from int_sample_anchors
),

samples_ranked as (
    select
        samples_hashed.*,
        row_number() over (order by samples_hashed.sample_hash) as sample_rank
    from samples_hashed
),

anchors_ranked as (
    select
        samples_hashed.segment,
        samples_hashed.anchor_id,
        any_value(samples_hashed.anchor_hash) as anchor_hash,
        count(*) as n_anchor_samples
    from samples_hashed
    group by samples_hashed.segment, samples_hashed.anchor_id
),

anchors_cumulated as (
    select
        anchors_ranked.*,
        -- samples already taken by the anchors before this one
        coalesce(
            sum(anchors_ranked.n_anchor_samples) over (
                order by anchors_ranked.anchor_hash
                rows between unbounded preceding and 1 preceding
            ),
            0
        ) as samples_before
    from anchors_ranked
),

anchors_in_val as (
    select
        anchors_cumulated.*,
        anchors_cumulated.samples_before < int_split_sizes.n_val as is_val
    from anchors_cumulated
    cross join int_split_sizes
),

val_taken as (
    select
        coalesce(
            sum(anchors_in_val.n_anchor_samples) filter (where anchors_in_val.is_val), 0
        ) as n_val_taken
    from anchors_in_val
),

anchors_split as (
    select
        anchors_in_val.segment,
        anchors_in_val.anchor_id,
        case
            when anchors_in_val.is_val then 'val'
            when anchors_in_val.samples_before - val_taken.n_val_taken
                < int_split_sizes.n_test then 'test'
            else 'train'
        end as anchor_split
    from anchors_in_val
    cross join val_taken
    cross join int_split_sizes
),

samples_split as (
    select
        samples_ranked.segment,
        samples_ranked.anchor_id,
        samples_ranked.frame,
        case
            when $split = 'vehicle' then anchors_split.anchor_split
            when samples_ranked.sample_rank <= int_split_sizes.n_val then 'val'
            when samples_ranked.sample_rank <= int_split_sizes.n_val + int_split_sizes.n_test
                then 'test'
            else 'train'
        end as split
    from samples_ranked
    cross join int_split_sizes
    inner join anchors_split
        on samples_ranked.segment = anchors_split.segment
        and samples_ranked.anchor_id = anchors_split.anchor_id
)

select * from samples_split
