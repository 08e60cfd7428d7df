"""Many flights at once: the process pool and Dask, comparisons and robustness sweeps."""
