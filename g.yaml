planner_options:
  bit_star: {batch_size: -5}
