-- int_samples: the samples of SPEC §3 and the split each one belongs to.
-- one row per (segment, target_id, frame).
-- Split, reproducible without a random generator:
--   random:  validation = the n_val samples with the smallest
--            sha256('{seed}/{segment}/{target_id}/{frame}'), test = the next n_test;
--   vehicle: whole targets in the order of sha256('{seed}/{segment}/{target_id}')
--            until at least n_val samples are in validation, then the same for test.
-- The sizes come from int_split_sizes.
-- parameters: $split, $seed
with

int_candidates_judged as (
    select * from int_candidates_judged
),

samples as (
    select int_candidates_judged.* exclude (is_sample, reject_reason)
    from int_candidates_judged
    where int_candidates_judged.is_sample
),

int_split_sizes as (
    select * from int_split_sizes
),

samples_hashed as (
    select
        samples.*,
        sha256(
            $seed::varchar || '/' || samples.segment || '/'
            || samples.target_id::varchar || '/' || samples.frame::varchar
        ) as sample_hash,
        sha256(
            $seed::varchar || '/' || samples.segment || '/' || samples.target_id::varchar
        ) as target_hash
    from samples
),

samples_ranked as (
    select
        samples_hashed.*,
        row_number() over (order by samples_hashed.sample_hash) as sample_rank
    from samples_hashed
),

targets_ranked as (
    select
        samples_hashed.segment,
        samples_hashed.target_id,
        any_value(samples_hashed.target_hash) as target_hash,
        count(*) as n_target_samples
    from samples_hashed
    group by samples_hashed.segment, samples_hashed.target_id
),

targets_cumulated as (
    select
        targets_ranked.*,
        -- samples already taken by the targets before this one
        coalesce(
            sum(targets_ranked.n_target_samples) over (
                order by targets_ranked.target_hash
                rows between unbounded preceding and 1 preceding
            ),
            0
        ) as samples_before
    from targets_ranked
),

targets_in_val as (
    select
        targets_cumulated.*,
        targets_cumulated.samples_before < int_split_sizes.n_val as is_val
    from targets_cumulated
    cross join int_split_sizes
),

val_taken as (
    select coalesce(sum(n_target_samples) filter (where is_val), 0) as n_val_taken
    from targets_in_val
),

targets_split as (
    select
        targets_in_val.segment,
        targets_in_val.target_id,
        case
            when targets_in_val.is_val then 'val'
            when targets_in_val.samples_before - val_taken.n_val_taken
                < int_split_sizes.n_test then 'test'
            else 'train'
        end as target_split
    from targets_in_val
    cross join val_taken
    cross join int_split_sizes
),

samples_split as (
    select
        samples_ranked.* exclude (sample_hash, target_hash, sample_rank),
        case
            when $split = 'vehicle' then targets_split.target_split
            when samples_ranked.sample_rank <= int_split_sizes.n_val then 'val'
            when samples_ranked.sample_rank <= int_split_sizes.n_val + int_split_sizes.n_test
                then 'test'
            else 'train'
        end as split
    from samples_ranked
    cross join int_split_sizes
    inner join targets_split
        on samples_ranked.segment = targets_split.segment
        and samples_ranked.target_id = targets_split.target_id
)

select * from samples_split
