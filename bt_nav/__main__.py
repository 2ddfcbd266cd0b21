"""`python -m bt_nav` runs the command-line interface."""

from bt_nav.cli.main import main

main()
