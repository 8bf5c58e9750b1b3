"""Example sessions shipped with dhscope (package data: YAML files, no code)."""
