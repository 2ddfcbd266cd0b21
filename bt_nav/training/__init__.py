"""Training the road-following models in the simulator: env, rendered data, runs, online learning.

This layer sits above `bt_nav.sim` and `bt_nav.policies` and joins them, so that policies never
import the simulator and the simulator never imports policies.
"""
