# Equal wall-time comparison (issue 3): the iteration cap is lifted, the run time is capped
# with --seconds.
planner:
  n_max: 1000000
