planner_options:
  bit_star: {batch_size: 2.5}
