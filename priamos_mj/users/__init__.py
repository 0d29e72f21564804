"""Who judges a skill during refinement (paper, Section 6; docs/design.md, "The refinement
protocol"): `simulated` (the simulated user, from the true pose), `person` (the protocol's
questions put to a person), `terminal` (a person at the terminal) and `window` (a person in
MuJoCo's viewer window). Each speaks `learning.refine.User`'s protocol in plain strings:
`priamos_mj` never imports `learning`."""

from priamos_mj.users.person import Option, PersonUser
from priamos_mj.users.simulated import SimulatedUser, UserConfig
from priamos_mj.users.terminal import TerminalUser
from priamos_mj.users.window import WindowConfig, WindowUser

__all__ = [
    "Option",
    "PersonUser",
    "SimulatedUser",
    "TerminalUser",
    "UserConfig",
    "WindowConfig",
    "WindowUser",
]
