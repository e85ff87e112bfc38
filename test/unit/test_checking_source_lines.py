"""Tests of cw1.checking.source_lines: the line of a student's node that holds a wrong DH value.

Each test writes a small ROS package (package.xml, src/<node>.py and the modules it imports)
in a temporary folder, in the ways students write their tables, and asks for the line of a
table difference (row, parameter, the student's value as the checker reads it off the frames).
The expected line numbers are found in the written text itself (the line that holds a marker
comment), not taken from the code under test.
"""
import json
import math
import textwrap

import pytest

from cw1.checking import feedback, source_lines

PI = math.pi


def package(tmp_path, files, name="cw1q5"):
    """A package folder holding ``files`` ({relative path: text}); the path of the first file."""
    root = tmp_path / name
    (root / "src").mkdir(parents=True)
    (root / "package.xml").write_text("<package><name>%s</name></package>\n" % name)
    paths = []
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(textwrap.dedent(text))
        paths.append(p)
    return str(paths[0])


def marked(path, mark="# <-"):
    """The numbers of the lines of a file that carry the marker comment."""
    with open(path) as fh:
        return [i + 1 for i, line in enumerate(fh) if line.rstrip().endswith(mark)]


def lines_of(path, param, row, value):
    return [(s.path, s.line) for s in source_lines.read_sources(path).value_lines(param, row, value)]


HEAD = ("    #!/usr/bin/python3\n"
        "    import math\n"
        "    import numpy as np\n"
        "    from math import pi\n")


@pytest.mark.parametrize("table, param, row, value, absent", [
    ("'d': [0.075, 0.0, 0.0, 0.0, 0.218],  # <-", "d", 1, 0.075, 2),
    ("'d': [75 / 1000, 0.0, 0.0, 0.0, 0.218],  # <-", "d", 1, 0.075, 2),
    ("'d': [7.5e-2, 0.0, 0.0, 0.0, 218e-3],  # <-", "d", 5, 0.218, 1),
    ("'alpha': [np.pi / 2, 0.0, 0.0, -np.pi / 2, 0.0],  # <-", "alpha", 1, PI / 2, 4),
    ("'alpha': [-math.pi/2, 0.0, 0.0, math.pi/2, 0.0],  # <-", "alpha", 4, PI / 2, 1),
    ("'alpha': [0.0, 0.0, 0.0, -pi / 4, 3 * pi / 2],  # <-", "alpha", 5, -PI / 2, 4),
    ("'theta': [0.0, -np.radians(90), 0.0, 0.3, 0.0],  # <-", "theta", 4, 0.3, 3),
])
def test_a_literal_or_arithmetic_in_a_list_of_five_is_named(tmp_path, table, param, row, value, absent):
    node = package(tmp_path, {"src/cw1q5b_node.py": HEAD + """\
    youbot_dh_parameters = {'a': [0.0, 0.155, 0.135, 0.0, 0.0],
                            %s
                            'theta': [0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0]}
    """ % table})
    assert lines_of(node, param, row, value) == [(node, marked(node)[0])]
    # the same value at another row, or for another parameter, is not there
    assert lines_of(node, param, absent, value) == []
    assert lines_of(node, "a" if param != "a" else "d", row, value) == []


def test_a_name_assigned_once_names_its_assignment(tmp_path):
    node = package(tmp_path, {"src/cw1q5b_node.py": HEAD + """\
    BASE = 0.075  # <-
    d5 = 218 / 1000  # <-
    a = [0.0, 0.155, 0.135, 0.0, 0.0]


    def table():
        twist = -np.pi / 2  # <-
        return {'a': a, 'alpha': [twist, 0.0, 0.0, twist, 0.0], 'd': [BASE, 0, 0, 0, d5],
                'theta': [0.0, -pi / 2, 0.0, -pi / 2, 0.0]}
    """})
    base, d5, twist = marked(node)
    assert lines_of(node, "d", 1, 0.075) == [(node, base)]
    assert lines_of(node, "d", 5, 0.218) == [(node, d5)]          # d5 = ... and the list's d5 both
    assert lines_of(node, "alpha", 1, -PI / 2) == [(node, twist)]
    assert lines_of(node, "alpha", 4, -PI / 2) == [(node, twist)]


def test_computed_values_are_not_named(tmp_path):
    node = package(tmp_path, {"src/cw1q5b_node.py": HEAD + """\
    import rospy
    plate = rospy.get_param('~plate', 0.072)
    height = 0.003
    height = height + 0.072
    d = [plate + 0.003, 0.0, 0.0, 0.0, 0.218]
    d2 = [height, 0.0, 0.0, 0.0, 0.218]
    lengths = [0.075 * k for k in range(5)]
    """})
    for value in (0.075, 0.0):
        assert lines_of(node, "d", 1, value) == []


def test_a_value_in_several_places_is_not_named(tmp_path):
    node = package(tmp_path, {"src/cw1q5b_node.py": HEAD + """\
    DH_5B = {'d': [0.075, 0.0, 0.0, 0.0, 0.218]}
    DH_5D = {'d': [0.075, 0.0, 0.0, 0.0, 0.185]}  # <-
    """})
    assert len(lines_of(node, "d", 1, 0.075)) == 2
    table = table_json([(1, "d", 0.075, 0.147, D1), (5, "d", 0.185, 0.218, "d5 = 0.185 m")], [D1, "d5 = 0.185 m"])
    pointers = source_lines.locate(source_lines.read_sources(node), table)
    assert pointers[0] is None and pointers[1].line == marked(node)[0]


def test_the_template_with_two_lists_of_five_names_the_right_one(tmp_path):
    """The template's table (two lists of five with 0.0 at index 3: a and d) beside a joint
    limits list: a4 = 0 is the 'a' list's, d1 = 0.155 (a2's number in row 1) is nowhere, an
    unnamed list is named only when no named one holds the value."""
    node = package(tmp_path, {"src/cw1q5b_node.py": HEAD + """\
    youbot_dh_parameters = {'a': [0.0, 0.155, 0.135, 0.0, 0.0],  # <-
                            'alpha': [-np.pi / 2, 0.0, 0.0, -np.pi / 2, 0.0],
                            'd': [0.147, 0.0, 0.0, 0.0, 0.2],  # <-
                            'theta': [0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0]}
    upper = [5.8, 2.6, 0.0, 3.5, 5.8]  # <-
    """})
    a_line, d_line, limits = marked(node)
    assert lines_of(node, "a", 4, 0.0) == [(node, a_line)]
    assert lines_of(node, "d", 5, 0.2) == [(node, d_line)]
    assert lines_of(node, "d", 1, 0.155) == []
    assert lines_of(node, "a", 3, 0.0) == [(node, limits)]          # only the unnamed list holds it
    assert lines_of(node, "d", 2, 2.6) == [(node, limits)]


def test_scalars_keywords_and_a_table_of_six_rows(tmp_path):
    node = package(tmp_path, {"src/cw1q5b_node.py": HEAD + """\
    a_2 = 0.15  # <-
    rows = np.array([72.0, 75.0, 0.0, 0.0, 0.0, 200.0])  # <-
    dh = {'alpha1': -pi / 2}  # <-


    def link():
        return standard_dh(a=0.0, alpha=0.0, d=0.0601, theta=0.0)  # <-
    """})
    a2, six, alpha1, kw = marked(node)
    assert lines_of(node, "a", 2, 0.15) == [(node, a2)]
    assert lines_of(node, "d", 5, 200.0) == [(node, six)]             # row i is element i of six
    assert lines_of(node, "d", 1, 75.0) == [(node, six)]
    assert lines_of(node, "d", 1, 72.0) == []                          # the base row is a part of frame 1
    assert lines_of(node, "alpha", 1, -PI / 2) == [(node, alpha1)]
    assert lines_of(node, "d", 3, 0.0601) == [(node, kw)]             # a keyword: any row


def test_the_imported_helpers_count_what_the_node_takes(tmp_path):
    """A module beside the node holds the table the node imports, and a second one it does not
    use; a Python package in src/ too; a module outside the package and a Python 2 file never."""
    node = package(tmp_path, {
        "src/cw1q5d_node.py": """\
        #!/usr/bin/python3
        from cw1q5b_node import forward_kinematics
        from tables import DH_5D
        import cw1q5.links as links
        print(links.TWIST)
        """,
        "src/cw1q5b_node.py": """\
        DH_5B = {'d': [0.147, 0.0, 0.0, 0.0, 0.218]}


        def forward_kinematics(dh, q, i):
            return dh['theta'][i] - q[i]  # <-
        """,
        "src/tables.py": """\
        DH_5D = {'d': [0.147, 0.0, 0.0, 0.0, 0.185],  # <-
                 'a': A}
        A = [0.033, 0.155, 0.135, 0.0, 0.0]  # <-
        OTHER = {'d': [0.147, 0.0, 0.0, 0.0, 0.3]}
        """,
        "src/cw1q5/__init__.py": "",
        "src/cw1q5/links.py": """\
        TWIST = [-1.5708, 0.0, 0.0, -1.5708, 0.1]  # <-
        """,
        "src/old.py": 'print "hello"\n'})
    root = tmp_path / "cw1q5" / "src"
    src = source_lines.read_sources(node)
    assert sorted(src.files) == sorted(str(root / n) for n in ("cw1q5d_node.py", "cw1q5b_node.py", "tables.py",
                                                                "cw1q5/links.py"))
    assert src.files[0] == node
    tables, a = marked(str(root / "tables.py"))
    assert lines_of(node, "d", 1, 0.147) == [(str(root / "tables.py"), tables)]   # DH_5B is not imported
    assert lines_of(node, "a", 1, 0.033) == [(str(root / "tables.py"), a)]        # what DH_5D uses
    assert lines_of(node, "d", 5, 0.3) == []                                      # OTHER is not used
    twist = marked(str(root / "cw1q5" / "links.py"))[0]
    assert lines_of(node, "alpha", 5, 0.1) == [(str(root / "cw1q5" / "links.py"), twist)]
    angle = marked(str(root / "cw1q5b_node.py"))[0]
    assert [(s.path, s.line) for s in src.angle_lines(-1)] == [(str(root / "cw1q5b_node.py"), angle)]
    assert src.angle_lines(1) == []
    outside = tmp_path / "elsewhere.py"
    outside.write_text("X = [0.5, 0.5, 0.5, 0.5, 0.5]\n")
    lone = package(tmp_path, {"src/n.py": "from elsewhere import X\nY = X\n"}, name="lone")
    assert source_lines.read_sources(lone).files == [lone]


@pytest.mark.parametrize("code, sign", [
    ("T = T @ dh(a[i], alpha[i], d[i], theta[i] - q[i])", -1),
    ("angle = theta - joint_theta", -1),
    ("angle = self.theta[i] - q[i]", -1),
    ("angle = -joints_readings[i] + dh_dict['theta'][i]", -1),
    ("angle = dh_dict['theta'][i] + msg.position[i]", 1),
    ("angle = theta[i] + -1 * q[i]", -1),
    ("angle = youbot_offsets[i] + q[i] + math.pi / 2", 1),
])
def test_the_line_of_the_joints_angle(tmp_path, code, sign):
    node = package(tmp_path, {"src/cw1q5b_node.py": HEAD + """\
    def fk(a, alpha, d, theta, q, i, joint_theta=0.0, msg=None, joints_readings=(), dh_dict=None,
           youbot_offsets=(), self=None):
        %s  # <-
        other = theta + offset
        more = q[i] - q[i - 1]
    """ % code})
    src = source_lines.read_sources(node)
    assert [(s.path, s.line) for s in src.angle_lines(sign)] == [(node, marked(node)[0])]
    assert src.angle_lines(-sign) == []


def table_json(differences, causes, millimetres=False):
    form = "millimetres" if millimetres else "standard"
    return {"student": [{"row": i, "form": form} for i in range(1, 6)], "reference": [],
            "differences": [dict(zip(("row", "param", "student", "reference", "words"), d)) for d in differences],
            "causes": causes}


BACKWARDS = textwrap.dedent(HEAD) + """\
youbot = {'a': [0.0, 0.155, 0.135, 0.0, 0.0],
          'alpha': [-np.pi / 2, 0.0, 0.0, -np.pi / 2, 0.0],
          'd': [0.075, 0.0, 0.0, 0.0, 0.2],  # <-
          'theta': [0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0]}


def forward_kinematics(dh_dict, joints_readings, up_to_joint=5):
    for i in range(up_to_joint):
        T = T.dot(standard_dh(dh_dict['a'][i], dh_dict['alpha'][i], dh_dict['d'][i],
                              dh_dict['theta'][i] - joints_readings[i]))  # <-
"""
SIGNS = "every joint turns the other way: θi − qi where the table has θi + qi"
D1 = "d1 = 0.075 m; the figure's is 0.147 m"
D5 = "d5 = 0.2 m; the figure's is 0.218 m"


def test_locate_and_annotate_keep_the_causes_and_the_words_the_same(tmp_path):
    """Every joint backwards with d1 and d5 wrong: each difference's words and the cause that
    names it get the same line; the check's cause, the causes joined, still splits into them."""
    node = package(tmp_path, {"src/cw1q5b_node.py": BACKWARDS})
    d_line, angle = marked(node)
    diffs = [(i, "sign", -1, 1, "arm_joint_%d turns the other way: θ%d - q%d" % (i, i, i)) for i in range(1, 6)]
    diffs += [(1, "d", 0.075000000001, 0.147, D1), (5, "d", 0.2, 0.218, D5), (2, "a", 0.16, 0.155, "a2 = 0.16 m")]
    table = table_json(diffs, [SIGNS, D1, D5, "a2 = 0.16 m"])
    pointers = source_lines.locate(source_lines.read_sources(node), table)
    assert [p.line if p else None for p in pointers] == [angle] * 5 + [d_line, d_line, None]
    out = source_lines.point_table(node, table)
    assert table["causes"] == [SIGNS, D1, D5, "a2 = 0.16 m"]                 # the input is not changed
    d_words = "cw1q5b_node.py line %d: `'d': [0.075, 0.0, 0.0, 0.0, 0.2],  # <-`" % d_line
    angle_words = "cw1q5b_node.py line %d: `dh_dict['theta'][i] - joints_readings[i]))  # <-`" % angle
    assert out["causes"] == [SIGNS + " — " + angle_words, D1 + " — " + d_words, D5 + " — " + d_words,
                             "a2 = 0.16 m"]
    assert [d["words"] for d in out["differences"]][4:] == [
        "arm_joint_5 turns the other way: θ5 - q5 — " + angle_words, D1 + " — " + d_words, D5 + " — " + d_words,
        "a2 = 0.16 m"]
    assert [source_lines.strip_pointer(c) for c in out["causes"]] == table["causes"]
    part = {"part": "q5b", "checks": [{"name": "5b geometry (a)", "status": "fail", "detail": "2 of 20 violated",
                                       "cause": "; ".join(out["causes"])}], "table": out}
    assert [c.text for c in feedback.part_causes(part)] == out["causes"]
    json.dumps(out, allow_nan=False)


def test_millimetres_are_looked_for_in_millimetres(tmp_path):
    node = package(tmp_path, {"src/cw1q5b_node.py": HEAD + """\
    youbot = {'a': [0.0, 150.0, 135.0, 0.0, 0.0],  # <-
              'd': [147.0, 0.0, 0.0, 0.0, 218.0]}
    """})
    words = "a2 = 0.15 m; the figure's is 0.155 m"
    table = table_json([(2, "a", 0.15, 0.155, words)], ["lengths in millimetres: …", words], millimetres=True)
    out = source_lines.point_table(node, table)
    shown = "youbot = {'a': [0.0, 150.0, 135.0, 0.0, 0.0],  # <-"
    assert out["causes"][1] == "%s — cw1q5b_node.py line %d: `%s`" % (words, marked(node)[0], shown)
    assert out["causes"][0] == "lengths in millimetres: …"
    assert source_lines.point_table(node, table_json([(2, "a", 0.15, 0.155, words)], [words]))["causes"] == [words]


def test_a_theta_offset_found_nowhere_points_at_the_angle_line(tmp_path):
    node = package(tmp_path, {"src/cw1q5b_node.py": HEAD + """\
    def fk(theta, q, i):
        return theta[i] + q[i] + 0.3  # <-
    """})
    words = "θ3 offset = 0.3 rad (17.19 deg); the figure's is 0 rad (0 deg) (θ3 = offset + q3)"
    out = source_lines.point_table(node, table_json([(3, "theta", 0.3, 0.0, words)], [words]))
    assert out["causes"] == ["%s — cw1q5b_node.py line %d: `return theta[i] + q[i] + 0.3  # <-`"
                             % (words, marked(node)[0])]


def test_signs_of_different_lines_leave_the_cause_alone(tmp_path):
    """The sense of joint 1 (+q added, the reference's -q) and of joint 2 (-q) are on different
    lines: each difference gets its own, the one cause of both none."""
    node = package(tmp_path, {"src/cw1q5b_node.py": HEAD + """\
    def fk(theta, q):
        first = theta[0] + q[0]  # <-
        second = theta[1] - q[1]  # <-
    """})
    plus, minus = marked(node)
    cause = "polarity: the frames follow arm_joint_1 and arm_joint_2 turned the other way"
    table = table_json([(1, "sign", 1, -1, "arm_joint_1 turns the other way: θ1 + q1"),
                        (2, "sign", -1, 1, "arm_joint_2 turns the other way: θ2 - q2")], [cause])
    out = source_lines.point_table(node, table)
    assert out["causes"] == [cause]
    assert ["line %d" % n in d["words"] for d, n in zip(out["differences"], (plus, minus))] == [True, True]


def test_shortened_lines_and_unreadable_files(tmp_path):
    long_list = "'d': [0.075, 0.0, 0.0, 0.0, 0.218]"
    node = package(tmp_path, {"src/cw1q5b_node.py": HEAD + """\
    youbot = {'a': [0.0, 0.155, 0.135, 0.0, 0.0], 'alpha': [-np.pi / 2, 0.0, 0.0, -np.pi / 2, 0.0], %s, 'theta': [0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0]}  # `x`
    """ % long_list})
    found = source_lines.read_sources(node).value_lines("d", 1, 0.075)
    assert len(found) == 1
    text = found[0].text
    assert len(text) <= source_lines.MAX_TEXT and text.startswith("…") and text.endswith("…")
    assert "0.075" in text and "`" not in text
    bad = package(tmp_path, {"src/n.py": 'print "hello"\n'}, name="old")
    assert source_lines.read_sources(bad).files == []
    table = table_json([(1, "d", 0.075, 0.147, D1)], [D1])
    assert source_lines.point_table(bad, table) is table
    assert source_lines.point_table(None, table) is table
    assert source_lines.point_table(str(tmp_path / "missing.py"), table) is table
    with pytest.raises(ValueError):
        source_lines.read_sources(node).value_lines("b", 1, 0.0)


def test_pointer_words():
    line = source_lines.SourceLine("/x/src/cw1q5b_node.py", 37, "'d': [0.075, 0.0, 0.0, 0.0, 0.058]")
    words = source_lines.with_pointer(D1, line)
    assert words == D1 + " — cw1q5b_node.py line 37: `'d': [0.075, 0.0, 0.0, 0.0, 0.058]`"
    assert source_lines.strip_pointer(words) == D1
    assert source_lines.strip_pointer(D1) == D1
