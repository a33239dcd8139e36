"""The set-inversion engine for range readings: options, batches, tests, the solver loop, hypotheses."""
