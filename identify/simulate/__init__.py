"""Simulated recordings: the paper's protocol, and continuous takes, on a robot model.

The module map is in the README's "Layout" section."""
