"""The town: one map for every manoeuvre.

map (roads and junctions) · routes (lane graph, planner) · conflicts (which movements
cross or merge) · signals (conflict-free phase plans) · tracking (route-following lane
tracking) · world (the road, its model, route-following vehicles) · traffic (IDM that
gives way) · priority and perception (the spec's signals) · env (the world as an env) ·
options and manoeuvres (initiation/termination sets, the option envs) · chains
(handovers) · reference (Table 1 controllers that witness feasibility).
"""
