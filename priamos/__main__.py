"""`python -m priamos ...` runs the `priamos` command line."""

from priamos.cli.main import main

main()
