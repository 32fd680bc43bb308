"""Evaluation: studies and metrics over allocators, vehicles and scenarios."""
