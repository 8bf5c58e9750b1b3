"""The whole chain from every sample: ML refinement, uncertainty, planning.

The module map is in the README's "Layout" section."""
