"""Poses from bearings to known landmarks: near-optimal linear, ML, ToTal, robust triples."""
