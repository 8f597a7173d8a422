"""Experiment suites: the planning experiments of paper Tables 2–4 (and the formation
experiments of Tables 7–8), their records, statistics, tables and pictures.

It may import every other part of :mod:`uav_env`; nothing in :mod:`uav_env` imports it.
"""
