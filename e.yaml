planner_options:
  rrt_star: {snapshots: maybe}
