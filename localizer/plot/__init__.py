"""Plots as SVG text; the caller writes them."""
