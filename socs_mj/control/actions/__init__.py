"""The flock actions that change its make-up: Expansion (recruits from the depot), and
Split and Merge (two sub-flocks for two clusters). Each module holds its decision
rules and the executor the controller runs at the supervisor's rate."""
