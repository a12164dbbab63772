"""Exact references for small instances: the proven optimum of 1 UAV-1 UGV missions and a proven
lower bound for teams with one UGV, by dynamic programming over (visited set, ground point)."""
