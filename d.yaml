planner_options: []
