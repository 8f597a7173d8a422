planner_options:
  ompl_bit_star: {simplify: 3}
