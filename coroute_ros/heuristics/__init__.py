"""The paper's bilevel heuristic baseline (section 3 and appendix): minimum set cover + TSP for the
UGVs (outer level), one energy-constrained VRP with time windows per subproblem for the UAVs (inner
level), all with OR-Tools. Never imports rclpy or torch."""
