"""The planning methods by name (`--method`, the planner node's `method`): the one layer above every planner."""
