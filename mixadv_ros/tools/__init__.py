"""Tools that start, measure or replay the node graph: the bringup (the launch file of
this package), process helpers, the graph benchmark and the offline trainer from a bag."""
