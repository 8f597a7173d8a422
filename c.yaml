planner_options:
  rrt_star_apf: {k_apf: abc}
