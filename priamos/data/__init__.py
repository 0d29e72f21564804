"""Data and its files, without MuJoCo (docs/design.md, "Layout"): what a range reading means
(`readings`, `sensors`, `sectors`, `angles`), demonstration files (`demos`), ROS bags
(`rosbag`), Minari datasets (`minari_io`), rerun recordings of a trial (`rerun_log`), and the
one atomic writer every file of the package is written through (`atomic`).

The simulation records into these formats and the experiments read them; a robot's own logs
reach the learner through them too.
"""
