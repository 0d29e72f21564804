"""The settings trees of the experiments: every setting of a config dataclass by one dotted
name (`learn.rbf.dist_tol`), the same on the command line, in a sweep's TOML, in Python and in
`results.json` (docs/design.md, "One settings tree")."""

from priamos.experiments.settings.dotted import (
    coerce,
    describe,
    dotted_fields,
    flat_values,
    with_settings,
)

__all__ = ["coerce", "describe", "dotted_fields", "flat_values", "with_settings"]
