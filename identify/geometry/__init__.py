"""The paper's geometry: points to joint axes, axis pairs, DH frames.

The module map is in the README's "Layout" section."""
