"""The simulated PRIAMOS in MuJoCo (docs/design.md, "Layout"): the dm-control task suite
(`suite`), its Physics and the physics step (`physics`, `stepping`), the base, the range
sensors (`sonar`, `laser`), the operator beside the robot, the scripted teacher and the
recording of its demonstrations (`demo_recording`), the users of refinement (`users`) and the
window (`window`: viewer and teleoperation).

Modules are imported by name (`from priamos.sim import suite`); importing this package loads
nothing, so `priamos.sim.gym`'s entry point loads MuJoCo only when an environment is made.
"""
