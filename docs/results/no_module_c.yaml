# DASRRT* without module C (all other modules on): the 200-seed length check of issue 3.
planner:
  module_c: false
