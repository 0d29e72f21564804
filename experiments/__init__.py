"""The paper's experiments, benchmarks and the `priamos` command line (docs/design.md, "Layout").

`cli` and `commands/` (one thin module per subcommand) on top; below them the libraries they
share: `replication/`, `comparison/`, `sweeps/`, `bench/`, `anatomy/`, and the modules for
refinement and skills in the suite, statistics, plots, backends, output folders and files."""
