planner_options: 0
