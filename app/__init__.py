"""dhscope's application layer: the command line and the viser viewer.

Builds on :mod:`identify`; :mod:`identify` never imports from here.
"""
