"""Synthetic NGSIM recordings: a vectorised microsimulation written in NGSIM's file shapes."""

from ngsim_pipeline.columns import COLUMNS
from ngsim_pipeline.synth.api import SynthConfig, SynthSummary, simulate, synthesize
from ngsim_pipeline.synth.columns import Recording
from ngsim_pipeline.synth.writers import write_recording

__all__ = [
    "COLUMNS",
    "Recording",
    "SynthConfig",
    "SynthSummary",
    "simulate",
    "synthesize",
    "write_recording",
]
