"""Policies: decision laws the behaviours apply (steering laws, learned road-following networks)."""
