"""Batches: one range localization per scan of a log or bag, in worker processes or on a Dask cluster.

Plain data in, records out: :mod:`~localizer.batch.source` turns a log or bag
into :class:`~localizer.batch.job.ScanItem` values, :func:`~localizer.batch.job.localize_scan`
turns one item into a record (a JSON-ready dict), and the runners
(:mod:`~localizer.batch.local`, :mod:`~localizer.batch.cluster`) hand the
records back in scan order through a bounded reorder buffer
(:mod:`~localizer.batch.reorder`).
"""
