"""Experiment suites: the planning experiments of paper Tables 2–4 (and the formation
experiments of Tables 7–8), their records, statistics, tables and pictures.

Layout: :mod:`~uav_env.experiments.planning` (the planner suites and their checks),
:mod:`~uav_env.experiments.runner` (worker processes), :mod:`~uav_env.experiments.records`
(one run's record, ``runs.csv``), :mod:`~uav_env.experiments.stats` (confidence intervals,
Welch tests), :mod:`~uav_env.experiments.tables` (markdown Tables 2–4),
:mod:`~uav_env.experiments.plots` (pictures), :mod:`~uav_env.experiments.runfiles` (run
files, planner options, output folders). Imports point one way: planning → runner, tables,
plots → records, stats.

It may import every other part of :mod:`uav_env`; nothing in :mod:`uav_env` imports it.
"""
