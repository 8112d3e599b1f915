"""``vl campaign``: many seeded lockstep landings under drawn conditions, on a local process pool
or a Dask cluster, with the rows, a summary, plots and a report (docs/campaign.md)."""
