"""analysis: looking at many runs. The run picture and plots, the fuzzy membership
figure, the offline TSP baseline, Table-2 comparisons and seed sweeps.

May import: every layer below it (core to io)."""
