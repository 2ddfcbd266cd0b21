"""The `bt-nav` command line: one module per command group, merged in `main`."""
