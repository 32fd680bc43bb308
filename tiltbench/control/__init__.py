"""Outer loops that produce pseudo-controls, the simulator step and the shared closed loop."""
