"""Where checks and axis limits are made once and kept: the user cache of derived checks
(:mod:`check_store`, with :func:`check_store.check_for`, which every caller uses to make a check)
and of the machine axis limits (:mod:`axis_store`)."""
