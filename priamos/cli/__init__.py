"""The `priamos` command line: `main` (the program), `commands` (one thin module per
subcommand) and `flags` (the options they share, defined once)."""
