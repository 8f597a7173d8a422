planner_options:
  rrt_star_apf: {params: {k_apf: 2}}
