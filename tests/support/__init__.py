"""Helpers shared by the tests: paths, the in-process CLI, random maps, the brute-force checker."""
