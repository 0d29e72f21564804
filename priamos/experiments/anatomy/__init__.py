"""The failure anatomy of runs, in the experiments: `ends` joins the skill's half of a run's end
(`priamos.learning.skill_anatomy`) and the simulation's (`priamos.sim.run_end`) into one `end`
object, counts
them and says what they show; `plots` draws them."""
