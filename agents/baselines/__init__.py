"""Baselines of the paper's Fig. 2a on its four-way intersection task (`task.py`): a flat
DQN over the whole task (`flat.py`) and a hierarchical DQN whose learned meta-controller
triggers the option policies (`hdqn.py`), against the program-triggered agents
(`benchmarks/sample_efficiency.py`)."""
