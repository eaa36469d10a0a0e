"""What runs the experiments: tasks and their computation (``tasks``), local or Dask execution
with a disk cache (``executor``), the run context (``context``), one-at-a-time sweeps
(``sweep``) and the report (``report``)."""
