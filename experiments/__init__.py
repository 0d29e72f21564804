"""The paper's experiments, benchmarks and the `priamos` command line."""
