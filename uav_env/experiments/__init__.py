"""Experiment suites: the planning experiments of paper Tables 2–4 (and the formation
experiments of Tables 7–8), their records, statistics, tables and pictures.

Layout: :mod:`~uav_env.experiments.runner` (the generic runner: tasks in worker processes,
rows streamed, resume, clean stops, crashing runs as failed rows) over
:mod:`~uav_env.experiments.store` (its table of record and run folder);
:mod:`~uav_env.experiments.planning` (the planner suites and their checks) with
:mod:`~uav_env.experiments.planner_worker` (one planner run), :mod:`~uav_env.experiments.records`
(one run's record, ``runs.csv``), :mod:`~uav_env.experiments.report` (tables and pictures of
a run folder), :mod:`~uav_env.experiments.stats` (confidence intervals, Welch tests),
:mod:`~uav_env.experiments.tables` (markdown Tables 2–4), :mod:`~uav_env.experiments.plots`
(pictures) and :mod:`~uav_env.experiments.runfiles` (run files, planner options). Imports point
one way: planning → report, planner_worker, runner, runfiles; report → tables, plots →
records, stats; records, planner_worker, runner → store.

It may import every other part of :mod:`uav_env`; nothing in :mod:`uav_env` imports it.
"""
