"""Drivers: the simulator and the real robot behind one `Driver` protocol."""
