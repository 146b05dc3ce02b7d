"""Simulated gaps and error metrics, shared by the demo, evaluation and training."""
