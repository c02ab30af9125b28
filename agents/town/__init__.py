"""The town: the one driving world of every agent.

map (roads and junctions) · routes (lane graph, planner) · conflicts (which movements
cross or merge) · signals (conflict-free phase plans) · tracking (route-following lane
tracking) · world (the road, its model, route-following vehicles) · traffic (IDM that
gives way) · density (traffic kept at N cars) · events (scenario events) · priority and
perception (the spec's signals) · env (the world as an env) · options
(initiation/termination sets) · option_envs (the option envs) · learning (the option envs
by name, as learners see them) · chains (handovers) · reference (Table 1 controllers that
witness feasibility) · stats (the traffic's figures).
"""
