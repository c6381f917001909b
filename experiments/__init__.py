"""The studies and benchmarks that reproduce the project's results: run each
from the checkout's root as ``python -m experiments.<name>``."""
