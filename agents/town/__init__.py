"""The town: one map for every manoeuvre (map), routes over its lane graph (routes), the
junctions' conflicts (conflicts) and signal plans (signals), route-following vehicles and
the world they drive in (world), and the spec's signals read from it (perception)."""
