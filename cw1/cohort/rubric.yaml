# The default rubric of grade_cohort.py (coursework 1 as the 2023-25 template lays it out).
# Copy it, change it and pass it with --rubric FILE; docs/checking.md ("The rubric") describes it.
schema: 1
# "Rodrigues" in Q4: rotation_vector (theta·u, as the course's own solution) or also_classical
# (tan(theta/2)·u earns the marks too; the feedback still names which one was returned).
rodrigues: rotation_vector
name: coursework 1 (template of 2023-25), 100 marks

# Where each part's node is. Keys are the checker's parts of a --run command: q4 (the rotation
# services), q5b, q5d (the tf frames). package: the ROS package; file: the template's program
# without .py (found in src/ or scripts/, or a C++ executable of that name); build: the packages
# that part needs, built alone when the whole stack does not build; rotmat: also grade
# rotmat2quat (the 2019-21 coursework; gives the part q4_rotmat).
nodes:
  q4:  {package: cw1q4, file: cw1q4_node, build: [cw1q4_srv, cw1q4], rotmat: false}
  q5b: {package: cw1q5, file: cw1q5b_node, build: [cw1q5]}
  q5d: {package: cw1q5, file: cw1q5d_node, build: [cw1q5]}

# Marks of each check, by the check names of the checker's --json result. A number is the
# marks of a check that passes; advice earns them too. {marks: N, advice: F} earns F * N for
# advice (0 <= F <= 1). Failed, errored or absent checks earn nothing; a missing part earns 0.
# Marks go only to what the coursework asks: "5b model (b)" (this package's own twist signs and
# theta offsets, where the figure allows others) earns nothing, so every valid 5b table earns
# every mark; "5d joint positions (b)" earns 3, since the template asks for the frames on the
# joint positions (frame 5 at arm_link_ee).
# Only checks the checker always reports earn marks here ("frames for every reading", for one,
# is a row only when some reading got no frames: its failure shows in the geometry anyway).
# table (Q5 parts): marks by the DH table the checker reads off the frames. When its check
# (level (a)) passes, all of them; when it fails, a fifth of frames for each frame published,
# a fifth of joints for each row driven by its joint turning its way, a fifth of links' marks
# of a parameter (a, alpha, d, theta offset; a number: shared equally) for each row where it is
# the reference's; no frames earn nothing (docs/checking.md, "The rubric").
parts:
  q4_zyx:
    field layout: 2
    identity: 2
    random: 8
    q and -q: 2
    pitch +-90 deg: 3
    pitch within 1e-7 of +-90 deg: 2
    tiny angles: 2
    half turns: 2
    w < 0: 2
  q4_rodrigues:
    field layout: 2
    identity: 2
    random: 8
    q and -q: 2
    pitch +-90 deg: 3
    pitch within 1e-7 of +-90 deg: 2
    tiny angles: 2
    half turns: 2
    w < 0: 2
  q5b:
    frames found: 3
    table: {check: 5b geometry (a), frames: 4, joints: 6, links: 12}
  q5d:
    frames found: 3
    table: {check: 5d DH frames (a), frames: 4, joints: 5, links: 10}
    5d joint positions (b): {marks: 3, advice: 0}
