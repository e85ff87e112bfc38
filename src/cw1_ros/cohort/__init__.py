"""grade_cohort.py's side that runs things: the sandbox, the build, the checker, the workers.

* :mod:`.sandbox`: a bubblewrap sandbox per run (or none, ``--no-sandbox``), limits, killing,
  the checker's result channel;
* :mod:`.capacity`: a cgroup per run (processes and memory together), the watched work folder;
* :mod:`.build`: catkin_make of the stack, else of each part's packages alone;
* :mod:`.grade`: one student, from intake to ``OUT/<student>/``;
* :mod:`.pool`: the workers, the progress bar, Ctrl-C;
* :mod:`.cli`: the program (``scripts/grade_cohort.py``).

What is decided without running anything is :mod:`cw1.cohort` (no ROS import there).
"""
