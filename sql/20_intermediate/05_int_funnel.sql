-- int_funnel: the selection funnel of docs/selection.md §2, as the paper reports it.
-- one row per segment: its vehicles, then how many remain after each criterion in
-- order (t1_vehicles = after T1, ..., t5_vehicles = the targets).
-- parameters: none
with

int_targets_selected as not materialized (
    select * from int_targets_selected
),

stg_segments as not materialized (
    select * from stg_segments
),

funnel as (
    select
        int_targets_selected.segment,
        count(*) as vehicles,
        count(*) filter (where int_targets_selected.passes_t1) as t1_vehicles,
        count(*) filter (
            where int_targets_selected.passes_t1 and int_targets_selected.passes_t2
        ) as t2_vehicles,
        count(*) filter (
            where int_targets_selected.passes_t1
            and int_targets_selected.passes_t2
            and int_targets_selected.passes_t3
        ) as t3_vehicles,
        count(*) filter (
            where int_targets_selected.passes_t1
            and int_targets_selected.passes_t2
            and int_targets_selected.passes_t3
            and int_targets_selected.passes_t4
        ) as t4_vehicles,
        count(*) filter (where int_targets_selected.is_target) as t5_vehicles
    from int_targets_selected
    group by int_targets_selected.segment
),

-- a built segment without rows still gets its line (all zeros)
funnel_all_segments as (
    select
        stg_segments.segment,
        coalesce(funnel.vehicles, 0) as vehicles,
        coalesce(funnel.t1_vehicles, 0) as t1_vehicles,
        coalesce(funnel.t2_vehicles, 0) as t2_vehicles,
        coalesce(funnel.t3_vehicles, 0) as t3_vehicles,
        coalesce(funnel.t4_vehicles, 0) as t4_vehicles,
        coalesce(funnel.t5_vehicles, 0) as t5_vehicles
    from stg_segments
    left join funnel on stg_segments.segment = funnel.segment
    where stg_segments.is_built
)

select * from funnel_all_segments
