"""Where calls run: the process pool and Dask (:mod:`.workers`), a service of sweeps, orbits and the advisor."""
