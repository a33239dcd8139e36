"""File formats in and out; io.load is the one place that recognises what a file is."""
