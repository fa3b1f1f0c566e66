"""The one exception type the model package raises for problems a user can fix."""

from __future__ import annotations


class ModelError(Exception):
    """A problem with shards, a run folder or a request, with a message meant for people.

    The CLI prints the message (no traceback) and exits with code 1, as it does for
    ``ngsim_pipeline.errors.NgsimError``; ``model`` does not import ``ngsim_pipeline``.
    """


class ModelNote(UserWarning):
    """Something a user should know that does not stop the command (the CLI prints ``note:``)."""
