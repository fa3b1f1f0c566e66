-- stg_cslstm_segments: the recordings of the input and their CS-LSTM dataset id.
-- one row per segment.
-- ds_id is the segment's position in $cslstm_segments (docs/cslstm.md §1: 1-3 US-101, 4-6 I-80);
-- a segment not in that table, or not built (stg_segments), is skipped. skip_reason is
-- written into the manifest and printed by `ngsim build`, so its values are kept as text.
-- task: cslstm
-- parameters: $cslstm_segments
with

stg_segments as not materialized (
    select * from stg_segments
),

segments_numbered as (
    select
        stg_segments.segment,
        stg_segments.location,
        stg_segments.source_shape,
        nullif(list_position($cslstm_segments, stg_segments.segment), 0)::tinyint as ds_id,
        stg_segments.is_built as is_input_built
    from stg_segments
),

segments_flagged as (
    select
        segments_numbered.*,
        (segments_numbered.ds_id is not null and segments_numbered.is_input_built) as is_built,
        case
            when segments_numbered.ds_id is null then 'not a recording of the protocol'
            when not segments_numbered.is_input_built then 'location not built'
        end as skip_reason
    from segments_numbered
)

select * from segments_flagged
