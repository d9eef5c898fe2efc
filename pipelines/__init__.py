"""Pipelines that run sttlog over many logs (the fleet analysis on Dask lives here)."""
