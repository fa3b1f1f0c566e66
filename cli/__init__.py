"""The `ngsim` command line: one module per command, no logic of its own."""
