"""Many runs at once: the validation table, parameter sweeps (spec, local pool or Dask) and the shared job
runner (subprocess, timeout, signals, provenance) that the benchmarks use too."""
