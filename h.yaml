planner_options:
  rrt_star_apf: 
