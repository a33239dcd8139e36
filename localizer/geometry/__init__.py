"""Geometry with guarantees: outward-rounded intervals, ray casting, distance fields, grid tracing."""
