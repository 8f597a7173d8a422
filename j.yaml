planner: {step_mode: bogus}
