-- stg_segments: the recordings of the input and whether this build uses them.
-- one row per segment.
-- Per-segment files are built whatever their site; from a combined CSV only the
-- locations in $combined_locations are (the paper preset: us-101).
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
)

select * from segments_flagged
