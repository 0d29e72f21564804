"""How experiments run, apart from what they compute: local worker processes or Ray
(`backends`, `pool`), children that end with the command (`child_processes`), Ctrl-C and
SIGTERM (`interrupts`), output folders with their lock and settings (`outfolder`), a
replication's per-seed files (`seed_files`), input and output paths checked before any work
(`paths`), and the versions a result was made with (`versions`)."""
