"""The gait-map study (python -m experiments.gait_map)."""
