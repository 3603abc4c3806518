"""`mission-gen sweep`: one area planned at every combination of cell size, resolution, planner,
local pattern and radio seed, to choose the options of `plan` from measured figures.

run.py plans the combinations (here, in N processes or on a Dask cluster: the same rows),
choose.py marks the Pareto-optimal rows and picks the recommendation, plot.py draws them.
"""
