"""Grading a cohort: the parts of grade_cohort.py that decide, without running anything (no ROS).

What runs student code (the build, the sandbox, the checker, the workers) is
:mod:`cw1_ros.cohort`; this package decides everything else:

* :mod:`.students`: who is who in a cohort folder (Moodle's names, keys);
* :mod:`.unpack`: safe intake of folders and archives (traversal, links, size and count limits);
* :mod:`.stack`: the coursework's packages and the node that answers each part;
* :mod:`.normalise`: what is changed in the copy (line endings, run bits, ``#!`` lines);
* :mod:`.rubric`: the rubric YAML (``rubric.yaml`` is the default) and marks of a part;
* :mod:`.results`: the checker's ``--json`` result, a student's record, the status rule;
* :mod:`.cache`, :mod:`.shard`: re-run keys and shards; :mod:`.buildlog`: a build's first error;
* :mod:`.limits`: the capacity of a sandbox (processes, memory, disk) in numbers and in words;
* :mod:`.report`, :mod:`.gradebook`, :mod:`.summary`, :mod:`.summary_md`, :mod:`.chart`:
  the outputs (Markdown, CSV, statistics, PNG); :mod:`.outputs`: writing them, and merging;
* :mod:`.webpage`, :mod:`.index_page`: the students' HTML pages and the marker's index;
  :mod:`.moodle`: Moodle's grading worksheet filled in, and the feedback zip.
"""
