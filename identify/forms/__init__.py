"""Ways of writing one chain (standard/modified DH, Hayati, POE) and their formats.

The module map is in the README's "Layout" section."""
