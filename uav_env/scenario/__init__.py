"""Scenes: data types, file format, shipped scenes, generators and importers."""
