-- stg_segments: the recordings of the input and whether this build uses them.
-- one row per segment.
-- Per-segment files are built whatever their site; from a combined CSV only the
-- locations in $combined_locations are (the paper preset: us-101).
-- segment_key numbers the built segments 1, 2, ... in name order (null for the others):
-- the windows of the smoothing and of the plausibility report sort it instead of the
-- name, and all of them number alike because they read it from here.
-- task: stp, mtp, cslstm
-- parameters: $combined_locations
with

ingest_report as not materialized (
    select * from ingest_report
),

segments_flagged as (
    select
        ingest_report.segment::varchar as segment,
        ingest_report.location::varchar as location,
        ingest_report.source_shape::varchar as source_shape,
        (
            ingest_report.source_shape <> 'combined'
            or list_contains($combined_locations, ingest_report.location)
        ) as is_built
    from ingest_report
),

segments_keyed as (
    select
        segments_flagged.*,
        case
            when segments_flagged.is_built
                then row_number() over (
                        partition by segments_flagged.is_built order by segments_flagged.segment
                    )
        end::integer as segment_key
    from segments_flagged
)

select * from segments_keyed
