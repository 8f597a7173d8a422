planner_options:
  dasrrt_star: {step_mode: bogus}
