"""The failure anatomy of runs, in the experiments: `ends` joins the skill's half of a run's end
(`learning.anatomy`) and the simulation's (`priamos_mj.run_end`) into one `end` object, counts
them and says what they show; `plots` draws them."""
