"""The subcommands of the ``powerhead`` console script, one module each."""
