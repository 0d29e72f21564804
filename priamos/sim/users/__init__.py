"""Who judges a skill during refinement (paper, Section 6; docs/design.md, "The refinement
protocol"): `simulated` (the simulated user, from the true pose), `person` (the protocol's
questions put to a person), `terminal` (a person at the terminal) and `window_user` (a person in
MuJoCo's viewer window). Each speaks `priamos.learning.refine.User`'s protocol in plain strings:
`priamos.sim` never imports `priamos.learning`."""

from priamos.sim.users.person import Option, PersonUser
from priamos.sim.users.simulated import SimulatedUser, UserConfig
from priamos.sim.users.terminal import TerminalUser
from priamos.sim.users.window_user import WindowConfig, WindowUser

__all__ = [
    "Option",
    "PersonUser",
    "SimulatedUser",
    "TerminalUser",
    "UserConfig",
    "WindowConfig",
    "WindowUser",
]
