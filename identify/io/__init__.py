"""Reading what users hand us: recordings, tracker files, takes, robots, URDFs.

The module map is in the README's "Layout" section."""
