"""A control period's physics: `period` (the step behind `physics.Physics.step`), `layout` (what
it looks up once per model) and `kernel` with `_kernel.c` (the period in one compiled call)."""
