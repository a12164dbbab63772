"""The search's moves, one operator per module (engine.py says what an operator is)."""
