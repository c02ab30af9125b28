"""hprl.shield: the safety shield around the manoeuvre agents (not built yet).

It will wrap the shipped agents with the shield generated from `specs/driving.ltl`: pass the
agent's `hprl.agents.control.Control` through when safe, substitute the property's safe
control when not.
"""
