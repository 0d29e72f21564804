"""Demonstration files: HDF5 in robomimic's layout, checksummed and written atomically.

One import for everything about them; each idea lives in its own module: `file_format` (the
layout, `Episode` and `DemoSet`, the checks and the content digest; its docstring describes the
layout), `writer` (`DemoWriter`), `reader` (`load`), `summary` (`summarize`) and `impairment`
(which sensors the operator impaired, detected from the readings). MuJoCo-free: a robot's logs
are read and written without the physics. ROS bags are imported and exported beside them, in
`priamos.data.rosbag`.
"""

from priamos.data.demos.file_format import (
    _DIGEST_ATTR,
    FORMAT_VERSION,
    ROBOMIMIC_GYM_TYPE,
    DemoFileError,
    DemoSet,
    Episode,
    _digest,
    _read_tree,
    _set_attr,
    _write_tree,
    next_observations,
    robomimic_env_args,
)
from priamos.data.demos.reader import describe_bytes, load
from priamos.data.demos.summary import summarize
from priamos.data.demos.writer import DemoWriter

__all__ = [
    "FORMAT_VERSION",
    "ROBOMIMIC_GYM_TYPE",
    "_DIGEST_ATTR",
    "DemoFileError",
    "DemoSet",
    "DemoWriter",
    "Episode",
    "_digest",
    "_read_tree",
    "_set_attr",
    "_write_tree",
    "describe_bytes",
    "load",
    "next_observations",
    "robomimic_env_args",
    "summarize",
]
