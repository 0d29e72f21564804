"""The paper's experiments, benchmarks and the `priamos` command line (docs/design.md, "Layout").

`cli` and `commands/` (one thin module per subcommand) on top; below them the libraries they
share: `replication/`, `comparison/`, `sweeps/`, `bench/`, `anatomy/`, and the modules for
refinement and skills in the suite, statistics, plots, backends, output folders and files."""

# priamos_mj first: its offscreen GL default (MUJOCO_GL=egl where there is no display) must be
# in place before a library here imports dm_control or shimmy, which fix the backend on import.
import priamos_mj  # noqa: F401
