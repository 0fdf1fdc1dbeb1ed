"""Workflow: a config made into a run and a run file (``job``), the objects a config names
(``problem``), sweeps and ensembles on a local pool or a dask cluster, the per-run error
estimate, and the report of a run file (``inspection``)."""
