planner_options:
  rrt_star_apf: {k_apf: 2}
  rrt_star_apf2: {}
