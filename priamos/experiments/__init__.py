"""The paper's experiments on the simulation (docs/design.md, "Layout"): the per-seed
replication (`replication/`), the comparison with other learners (`comparison/`,
`baselines/`), sweeps over settings (`sweeps/`), the benchmark (`bench/`), the failure anatomy
(`anatomy/`), the learner's steps in the suite (`suite_skills`, `suite_refinement`,
`reproduction`, `diagnosis`), statistics and pictures; how they run (processes, Ray, output
folders) is `runs/`.

`priamos/__init__` has set the offscreen GL default (MUJOCO_GL=egl where there is no display)
before anything here imports dm_control or shimmy, which fix the backend on import."""
