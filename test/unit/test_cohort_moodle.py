"""What goes back to Moodle: the grading worksheet filled in byte for byte, read the way Moodle's
importer reads it, and the feedback zip's folders parsed the way its zip importer parses them
(no ROS; the cohort and the worksheet are hand-written fixtures, test/fixtures/cohort/graded_cohort.py).

The importers are re-implemented here from reading Moodle's PHP (mod/assign/feedback/offline/
importgradeslib.php and locallib.php: the columns by their exact English headers, "Participant "
cut off Identifier, a grade an empty cell or a number within 0..Maximum Grade;
mod/assign/feedback/file/importziplib.php, is_valid_filename_for_import: each path part split on
"_" into at most five fields, the participant id the second, the plugin type and name the third
and fourth).
"""
import csv
import datetime
import io
import json
import os
import sys
import zipfile

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "fixtures", "cohort"))

import graded_cohort as fx  # noqa: E402

from cw1.cohort import moodle, outputs  # noqa: E402
from cw1.cohort.rubric import load_rubric  # noqa: E402
from cw1.cohort.students import parse_entry_name, participant_id  # noqa: E402

RUBRIC = load_rubric()
#: The grades the worksheet must get (Maximum Grade 30, the rubric's total 100): marks by hand
#: from the fixture (1002: random 8 and w < 0 2 lost; 1004: the 5b table's 22 lost (its check
#: failed, no table: by the check alone) and the 5d joint positions' 3, advice worth 0 by the
#: rubric; 1003 did not build).
EXPECTED_GRADES = {"1001": "30.00", "1002": "27.00", "1003": "0.00", "1004": "22.50"}
UNTOUCHED_ROWS = ("Participant 1006", "Participant 1007")     # no submission; not graded (error)


def php_fputcsv_field(value):
    """A field as PHP's fputcsv writes it: quoted when it holds the delimiter, the enclosure, the
    escape character or white space, the enclosure doubled."""
    if any(ch in value for ch in ',"\\ \t\r\n'):
        return '"' + value.replace('"', '""') + '"'
    return value


def importer_rows(data):
    """(header, rows) of a worksheet the way Moodle's csv_import_reader reads it: the BOM trimmed,
    line ends made LF, then fgetcsv (Python's csv reads the same RFC 4180 quoting)."""
    text = data.decode("utf-8")
    if text.startswith("\ufeff"):
        text = text[1:]
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    records = list(csv.reader(io.StringIO(text, newline="")))
    return records[0], records[1:]


def graded(tmp_path, line_end="\n", worksheet=True):
    out = str(tmp_path / "out")
    keys = fx.write_cohort(out)
    sheet = None
    if worksheet:
        sheet = str(tmp_path / "grading-worksheet.csv")
        with open(sheet, "wb") as fh:
            fh.write(fx.worksheet_bytes(line_end))
    outputs.write_outputs(out, keys, RUBRIC, dict(fx.RUN), sheet)
    return out


@pytest.mark.parametrize("line_end", ["\n", "\r\n"], ids=["LF (as downloaded)", "CRLF (saved by a spreadsheet)"])
def test_worksheet_round_trip_changes_only_grade_and_feedback(tmp_path, line_end):
    out = graded(tmp_path, line_end)
    with open(os.path.join(out, "moodle", "grades.csv"), "rb") as fh:
        data = fh.read()
    assert data.startswith(b"\xef\xbb\xbf")
    header, rows = importer_rows(data)
    assert header == next(csv.reader([",".join(fx.WORKSHEET[0])]))        # column order kept
    by_id = {r[0]: r for r in rows}
    assert list(by_id) == ["Participant 1001", "Participant 1002", "Participant 1003", "Participant 1004",
                           "Participant 1006", "Participant 1007"]
    # every byte but the Grade and Feedback comments cells of the graded rows: the fixture's own
    expected_rows = [list(fx.WORKSHEET[0])]
    for raw in fx.WORKSHEET[1:]:
        raw = list(raw)
        ident = next(csv.reader([raw[0]]))[0]
        if ident not in UNTOUCHED_ROWS:
            raw[fx.GRADE] = php_fputcsv_field(by_id[ident][fx.GRADE])
            raw[fx.FEEDBACK] = php_fputcsv_field(by_id[ident][fx.FEEDBACK])
        expected_rows.append(raw)
    assert data == fx.worksheet_bytes(line_end, rows=expected_rows)
    assert {i[len("Participant "):]: r[fx.GRADE] for i, r in by_id.items() if i not in UNTOUCHED_ROWS} \
        == EXPECTED_GRADES
    for ident in UNTOUCHED_ROWS:
        assert by_id[ident][fx.GRADE] == ""
    assert by_id["Participant 1006"][fx.FEEDBACK] == "<p>Extension agreed,\nsee me</p>"   # kept, over two lines
    assert by_id["Participant 1002"][1] == "Seán O'Brien, Jr"


def test_feedback_comments_are_short_escaped_html(tmp_path):
    out = graded(tmp_path)
    with open(os.path.join(out, "moodle", "grades.csv"), "rb") as fh:
        _, rows = importer_rows(fh.read())
    comments = {r[0]: r[fx.FEEDBACK] for r in rows}
    sean, chen = comments["Participant 1002"], comments["Participant 1004"]
    assert sean.startswith("<p><strong>Marks: 90 of 100 (grade 27.00 of 30.00)</strong>")
    assert "<li>Q4 quat2zyx: 15 of 25: asin of an argument past +-1 (cw1q4_node.py line 12)</li>" in sean
    assert "<li>Q5b: 25 of 25</li>" in sean and "report.html" in sean
    assert "<li>Q5b: 3 of 25: joint 2 is off by pi/2 &lt;script&gt;" in chen
    assert "<script" not in chen and "<img" not in chen
    assert all(len(c) <= moodle.FEEDBACK_LIMIT for c in comments.values())
    # a cause of 5,000 characters is shortened to keep the comment within the limit
    entry = moodle.FeedbackEntry("1", "1", "A", "graded", 50, [("q5b", 0, 25, "x" * 5000), ("q5d", 25, 25, "")], "")
    text = moodle.feedback_comment(entry, 100, "15.00", "30.00")
    assert len(text) <= moodle.FEEDBACK_LIMIT and "<li>Q5b: 0 of 25: xxx" in text and "<li>Q5d: 25 of 25</li>" in text


@pytest.mark.parametrize("line_end", ["\n", "\r\n"])
def test_written_worksheet_parses_as_moodles_importer_reads_it(tmp_path, line_end):
    out = graded(tmp_path, line_end)
    with open(os.path.join(out, "moodle", "grades.csv"), "rb") as fh:
        header, rows = importer_rows(fh.read())
    idx = {name: header.index(name) for name in ("Identifier", "Grade", "Last modified (grade)", "Maximum Grade",
                                                 "Feedback comments")}
    grades = {}
    for r in rows:
        assert len(r) == len(header)
        ident = r[idx["Identifier"]]
        assert ident.startswith("Participant ")
        pid = ident[len("Participant "):]
        assert pid.isdigit()
        if r[idx["Grade"]] == "":
            continue                                       # the importer skips an empty grade
        grade = float(r[idx["Grade"]])
        assert 0 <= grade <= float(r[idx["Maximum Grade"]])
        grades[pid] = grade
    assert grades == {k: float(v) for k, v in EXPECTED_GRADES.items()}
    # Last modified (grade) as Moodle wrote it: the import's check against newer grades still holds
    original = {r[0]: r[idx["Last modified (grade)"]] for r in importer_rows(fx.worksheet_bytes())[1]}
    assert {r[0]: r[idx["Last modified (grade)"]] for r in rows} == original


def test_unmatched_rows_and_submissions_are_listed(tmp_path):
    out = graded(tmp_path)
    facts = outputs.read_run(out)["moodle"]
    assert facts["rows_without_submission"] == ["Participant 1006"]
    assert facts["submissions_without_row"] == ["1005"]
    assert facts["not_graded"] == ["1007"] and facts["no_participant"] == ["alice"]
    assert facts["filled"] == 4 and facts["feedback_files"] == 5        # 1005 too: a participant, no row
    with open(os.path.join(out, "moodle", "unmatched.txt"), encoding="utf-8") as fh:
        text = fh.read()
    assert 'Participant 1006 (Frank "Frankie" Moe)' in text and "1005 (Dana Scully)" in text
    assert "1007 (Eve Error): error" in text and "\n  alice\n" in text
    assert "their feedback file is in feedback.zip" in text
    # the marker's page lists the student without a row as such, in its row and in the Moodle section
    with open(os.path.join(out, "index.html"), encoding="utf-8") as fh:
        page = fh.read()
    assert 'class="submissions-without-row">Submissions without a worksheet row: their feedback file is in ' \
        'feedback.zip' in page and "(1): 1005</p>" in page
    row = page[page.index('<tr data-key="1005">'):]
    assert "no worksheet row" in row[:row.index("</tr>")]
    assert "no worksheet row" not in page[page.index('<tr data-key="1001">'):page.index('<tr data-key="1002">')]


def test_worksheet_made_from_the_cohort_without_a_download(tmp_path):
    out = graded(tmp_path, worksheet=False)
    with open(os.path.join(out, "moodle", "grades.csv"), "rb") as fh:
        data = fh.read()
    assert data.startswith(b"\xef\xbb\xbf") and b"\r" not in data
    header, rows = importer_rows(data)
    assert header == ["Identifier", "Full name", "Email address", "Status", "Grade", "Maximum Grade",
                      "Grade can be changed", "Last modified (submission)", "Last modified (grade)", "Feedback comments"]
    by_id = {r[0]: r for r in rows}
    assert list(by_id) == ["Participant %d" % i for i in (1001, 1002, 1003, 1004, 1005, 1007)]   # not alice
    assert [by_id["Participant %d" % i][4] for i in (1001, 1002, 1003, 1004, 1005, 1007)] == \
        ["100.00", "90.00", "0.00", "75.00", "100.00", ""]
    assert all(r[5] == "100.00" for r in rows)
    when = datetime.datetime.fromisoformat(by_id["Participant 1001"][8])
    assert when.utcoffset() == datetime.timedelta(0)
    assert by_id["Participant 1002"][1] == "Seán O'Brien, Jr"
    with zipfile.ZipFile(os.path.join(out, "moodle", "feedback.zip")) as zf:
        assert len(zf.namelist()) == 5                                  # every graded Moodle student


@pytest.mark.parametrize("text, match", [
    ('Identifier,Grade,"Feedback comments"\n"Participant 1",,\n', r"no column Last modified \(grade\)"),
    ('Identifier," Grade","Last modified (grade)"\n"Participant 1",,-\n',       # the importer compares exactly
     r'no column Grade \(it has: Identifier,  Grade, Last modified \(grade\)\)'),
    ('Identifier,Grade,"Last modified (grade)","Maximum Grade"\n"Participant 1,,-,30\n', "ends inside a quoted field"),
    ('Identifier,Grade,"Last modified (grade)","Maximum Grade"\n"Participant 1",,-,30,extra\n',
     "record 2 of the worksheet has 5 cells"),
    ("", "empty"),
])
def test_bad_worksheets_are_refused(text, match):
    with pytest.raises(ValueError, match=match):
        moodle.parse_worksheet(text.encode("utf-8"))


def test_worksheet_not_utf8_is_refused():
    with pytest.raises(ValueError, match="not UTF-8"):
        moodle.parse_worksheet("Identifier,Grade\n\"Participant 1\",é\n".encode("latin-1"))


def test_a_maximum_that_is_no_number_is_named_with_its_row(tmp_path):
    out = str(tmp_path / "out")
    keys = fx.write_cohort(out)
    sheet = tmp_path / "w.csv"
    sheet.write_bytes('Identifier,Grade,"Maximum Grade","Last modified (grade)"\n"Participant 1001",,-,-\n'.encode())
    with pytest.raises(ValueError, match="row of Participant 1001 has no number in Maximum Grade \\(it has -\\)"):
        outputs.write_outputs(out, keys, RUBRIC, dict(fx.RUN), str(sheet))


def php_is_valid_filename_for_import(path, participants):
    """(participant, (plugin type, plugin name), filename) of a file of the zip as
    is_valid_filename_for_import finds them, or None (the file is ignored).  The zip is extracted
    under /import/; hidden files (a name starting with . or ~) are ignored."""
    base = path.rsplit("/", 1)[-1]
    if path.endswith("/") or base.startswith(".") or base.startswith("~"):
        return None
    parts = ("/import/" + path).split("/")
    while parts:
        part = parts.pop(0)
        info = part.split("_", 4)                      # PHP explode('_', $part, 5)
        if len(info) < 4:
            continue
        try:
            pid = int(info[1]) if info[1].strip().isdigit() else None
        except ValueError:
            pid = None
        if pid is None or pid not in participants:
            continue
        plugin = (info[2], info[3])
        if plugin != ("assignfeedback", "file"):
            continue
        if len(info) == 4:
            info.append("")
        parts.insert(0, info[4])
        return pid, plugin, "/".join(parts)
    return None


def test_feedback_zip_folders_parse_as_moodles_zip_importer_parses_them(tmp_path):
    out = graded(tmp_path)
    with zipfile.ZipFile(os.path.join(out, "moodle", "feedback.zip")) as zf:
        names = zf.namelist()
        found = {}
        for name in names:
            got = php_is_valid_filename_for_import(name, {1001, 1002, 1003, 1004, 1005, 1006, 1007})
            assert got is not None, name
            pid, plugin, filename = got
            assert plugin == ("assignfeedback", "file") and filename == "/report.html"
            found[pid] = zf.read(name)
    assert names[1] == "Seán O'Brien, Jr_1002_assignfeedback_file_/report.html"
    assert sorted(found) == [1001, 1002, 1003, 1004, 1005]   # 1005: no row, still a participant; 1007 not graded
    for pid, data in found.items():
        with open(os.path.join(out, str(pid), "report.html"), "rb") as fh:
            assert fh.read() == data                       # the student's page, the same bytes


@pytest.mark.parametrize("name, pid", [("Ann_Marie Lee", "12"), ("a/b\\c:d*e?f\"g<h>i|j", "7"), ("", "3")])
def test_feedback_folder_names_keep_the_participant_id_in_field_two(name, pid):
    folder = moodle.feedback_folder(name, pid)
    got = php_is_valid_filename_for_import(folder + "/report.html", {int(pid)})
    assert got == (int(pid), ("assignfeedback", "file"), "/report.html")
    assert "/" not in folder


def test_feedback_folder_needs_a_number():
    with pytest.raises(ValueError, match="participant id is a number"):
        moodle.feedback_folder("A", "alice")


@pytest.mark.parametrize("entry, pid", [
    ("Ann Lee_1001_assignsubmission_file_", "1001"),              # Moodle before 4.1
    ("Ann Lee_1001_assignsubmission_file", "1001"),               # Moodle 4.1 and later
    ("Ann Lee_1001_assignsubmission_file_cw1.zip", "1001"),       # the flat export
    ("Ann Lee_1001_assignsubmission_onlinetext_", "1001"),
    ("alice.tar.gz", ""), ("Ann Lee_x_assignsubmission_file_", ""),
])
def test_participant_id_of_a_submission_entry(entry, pid):
    assert participant_id(entry) == pid
    if pid:
        assert parse_entry_name(entry, True)[:2] == (pid, "Ann Lee")


def test_quote_field_matches_fputcsv():
    for value in ["", "-", "50.00", "Yes", "Participant 1", 'say "hi"', "a,b", "two\nlines", "tab\there", "back\\slash"]:
        assert moodle.quote_field(value) == php_fputcsv_field(value)


def test_merged_shards_fill_the_worksheet_as_one_run(tmp_path):
    one = graded(tmp_path)
    sheet = str(tmp_path / "grading-worksheet.csv")
    shards = []
    for i, keys in enumerate((["1001", "1003", "1005", "alice"], ["1002", "1004", "1007"])):
        out = str(tmp_path / ("shard%d" % i))
        fx.write_cohort(out)
        outputs.write_outputs(out, keys, RUBRIC, dict(fx.RUN, shard="%d/2" % (i + 1)), sheet)
        shards.append(out)
    merged = str(tmp_path / "merged")
    outputs.merge(shards, merged, worksheet=sheet)
    for name in ("grades.csv", "unmatched.txt"):
        with open(os.path.join(one, "moodle", name), "rb") as a, open(os.path.join(merged, "moodle", name), "rb") as b:
            assert a.read() == b.read(), name
    with zipfile.ZipFile(os.path.join(one, "moodle", "feedback.zip")) as a, \
            zipfile.ZipFile(os.path.join(merged, "moodle", "feedback.zip")) as b:
        assert a.namelist() == b.namelist()
        assert all(a.read(n) == b.read(n) for n in a.namelist())
    assert os.path.isfile(os.path.join(merged, "index.html"))


def test_a_timeout_is_left_to_the_marker(tmp_path):
    out = str(tmp_path / "out")
    keys = fx.write_cohort(out)
    path = os.path.join(out, "1004", "student.json")
    with open(path) as fh:
        record = json.load(fh)
    record["status"] = "timeout"          # the wall-time limit ended the check: not graded to the end
    with open(path, "w") as fh:
        json.dump(record, fh)
    sheet = tmp_path / "w.csv"
    sheet.write_bytes(fx.worksheet_bytes())
    outputs.write_outputs(out, keys, RUBRIC, dict(fx.RUN), str(sheet))
    with open(os.path.join(out, "moodle", "grades.csv"), "rb") as fh:
        rows = {r[0]: r for r in importer_rows(fh.read())[1]}
    assert rows["Participant 1004"][fx.GRADE] == "" and rows["Participant 1004"][fx.FEEDBACK] == ""
    assert rows["Participant 1002"][fx.GRADE] == "27.00"
    assert outputs.read_run(out)["moodle"]["not_graded"] == ["1004", "1007"]
    with zipfile.ZipFile(os.path.join(out, "moodle", "feedback.zip")) as zf:
        assert not any("_1004_" in n for n in zf.namelist())


# ---------------------------------------------------------------------------------------------
# Every layout of the worksheet Moodle writes: the columns of mod/assign/gradingtable.php by the
# assignment's settings, headed by mod_assign's English strings (lang/en/assign.php)
# ---------------------------------------------------------------------------------------------
#: A column of a worksheet and its cell in each row (participants 1001, 1002, 1004, 1006): raw
#: values, quoted by php_fputcsv_field as Moodle writes them.
_CELLS = {
    "Identifier": ["Participant 1001", "Participant 1002", "Participant 1004", "Participant 1006"],
    "Full name": ["Ann Lee", "Seán O'Brien, Jr", "Chen Li", 'Frank "Frankie" Moe'],
    "Email address": ["ann.lee@example.ac.uk", "sean.obrien@example.ac.uk", "chen.li@example.ac.uk", "frank@example.ac.uk"],
    "ID number": ["", "S2002", "S2004", ""],
    "Status": ["Submitted for grading", "Submitted for grading", "Submitted for grading", "No submission"],
    "Group": ["Lab A", "Lab A", "Lab B, Tuesday", "Lab A"],
    "Marker": ["Dr Who", "Dr Who", "", "Dr Who"],
    "Grade": ["20.00", "", "", ""],
    "Maximum Grade": ["30.00", "30.00", "30.00", "30.00"],
    "Maximum grade": ["30.00", "30.00", "30.00", "30.00"],
    "Scale": ["Pass,Fail", "Pass,Fail", "Pass,Fail", "Pass,Fail"],
    "Marking workflow state": ["In marking", "Not marked", "Not marked", "Not marked"],
    "Grade can be changed": ["Yes", "Yes", "Yes", "Yes"],
    "Last modified (submission)": ["Monday, 2 December 2025, 10:15 AM", "Monday, 2 December 2025, 11:40 PM",
                                   "Monday, 2 December 2025, 9:59 AM", "-"],
    "Online text": ['<p>My notes, "as asked":\nsee the zip</p>', "", "<p>a, b</p>", ""],
    "Last modified (grade)": ["Tuesday, 3 December 2025, 9:00 AM", "-", "-", "Wednesday, 4 December 2025, 1:30 PM"],
    "Feedback comments": ["<p>draft mark</p>", "", "", "<p>Extension agreed,\nsee me</p>"],
}
_BASE = ["Identifier", "Full name", "Status", "Grade", "Maximum Grade", "Grade can be changed",
         "Last modified (submission)", "Last modified (grade)", "Feedback comments"]


def _layout(*changes):
    """The base columns with changes: ("after", column, new), ("before", column, new), ("replace", old, new)."""
    cols = list(_BASE)
    for how, where, new in changes:
        i = cols.index(where)
        if how == "replace":
            cols[i] = new
        else:
            cols.insert(i + (how == "after"), new)
    return cols


LAYOUTS = {
    "Maximum Grade": _layout(),
    "Maximum grade": _layout(("replace", "Maximum Grade", "Maximum grade")),
    "Email address and ID number": _layout(("after", "Full name", "ID number"), ("after", "Full name", "Email address")),
    "Online text": _layout(("after", "Last modified (submission)", "Online text")),
    "Marking workflow and Marker": _layout(("before", "Grade", "Marker"),
                                           ("after", "Maximum Grade", "Marking workflow state")),
    "Group": _layout(("after", "Status", "Group")),
    "no feedback comments": _layout(("replace", "Feedback comments", "Last modified (grade)"))[:-1],
}


def _layout_bytes(cols, line_end="\n", cells=None):
    cells = cells or _CELLS
    rows = [[php_fputcsv_field(c) for c in cols]]
    for i in range(len(cells["Identifier"])):
        rows.append([php_fputcsv_field(cells[c][i]) for c in cols])
    return "\ufeff".encode("utf-8") + "".join(",".join(r) + line_end for r in rows).encode("utf-8")


def php_import(data, feedback_columns=("Feedback comments",)):
    """What Moodle's importer takes of a worksheet (importgradeslib.php init() and next()): the
    columns whose header is exactly the English string, the participant number cut off
    Identifier, {participant: (grade, modified, {feedback column: value})}; None when a column it
    needs is missing (the import fails)."""
    header, rows = importer_rows(data)
    index = {}
    for i, column in enumerate(header):
        for name in ("Grade", "Identifier", "Last modified (grade)") + tuple(feedback_columns):
            if column == name:
                index[name] = i
    if not all(n in index for n in ("Grade", "Identifier", "Last modified (grade)")):
        return None
    out = {}
    for r in rows:
        pid = r[index["Identifier"]][len("Participant "):]
        out[pid] = (r[index["Grade"]], r[index["Last modified (grade)"]],
                    {f: r[index[f]] for f in feedback_columns if index.get(f)})    # PHP: !empty($details['index'])
    return out


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
@pytest.mark.parametrize("line_end", ["\n", "\r\n"], ids=["LF", "CRLF"])
def test_every_worksheet_layout_round_trips(tmp_path, layout, line_end):
    cols = LAYOUTS[layout]
    out = str(tmp_path / "out")
    keys = fx.write_cohort(out)
    sheet = tmp_path / "worksheet.csv"
    sheet.write_bytes(_layout_bytes(cols, line_end))
    outputs.write_outputs(out, keys, RUBRIC, dict(fx.RUN), str(sheet))
    with open(os.path.join(out, "moodle", "grades.csv"), "rb") as fh:
        data = fh.read()
    imported = php_import(data)
    assert imported is not None
    grades = {pid: g for pid, (g, _, _) in imported.items()}
    assert grades == {"1001": "30.00", "1002": "27.00", "1004": "22.50", "1006": ""}
    comments = {pid: f.get("Feedback comments") for pid, (_, _, f) in imported.items()}
    if "Feedback comments" in cols:
        assert comments["1002"].startswith("<p><strong>Marks: 90 of 100 (grade 27.00 of 30.00)</strong>")
        assert comments["1006"] == "<p>Extension agreed,\nsee me</p>"
    # every byte but the Grade and Feedback comments cells of the graded rows is the download's own
    cells = {c: list(v) for c, v in _CELLS.items()}
    for i, pid in enumerate(("1001", "1002", "1004", "1006")):
        cells["Grade"][i] = grades[pid]
        if "Feedback comments" in cols:
            cells["Feedback comments"][i] = comments[pid]
    assert data == _layout_bytes(cols, line_end, cells)
    assert {pid: m for pid, (_, m, _) in imported.items()} == dict(zip(("1001", "1002", "1004", "1006"),
                                                                        _CELLS["Last modified (grade)"]))


def test_a_scale_assignment_is_refused_with_that_reason(tmp_path):
    cols = _layout(("replace", "Maximum Grade", "Scale"))
    with pytest.raises(ValueError, match="has a Scale column: its assignment is graded with a scale"):
        moodle.parse_worksheet(_layout_bytes(cols))
    out = str(tmp_path / "out")
    keys = fx.write_cohort(out)
    sheet = tmp_path / "w.csv"
    sheet.write_bytes(_layout_bytes(cols))
    with pytest.raises(ValueError, match="Scale column"):
        outputs.write_outputs(out, keys, RUBRIC, dict(fx.RUN), str(sheet))
    assert not os.path.exists(os.path.join(out, "moodle"))


@pytest.mark.parametrize("layout", sorted(set(LAYOUTS) - {"no feedback comments"}))
def test_only_a_scale_column_says_scale(layout):
    assert moodle.parse_worksheet(_layout_bytes(LAYOUTS[layout])).rows == 4


def test_no_maximum_column_is_named_with_the_headers_the_file_has():
    cols = [c for c in _BASE if c != "Maximum Grade"]
    with pytest.raises(ValueError) as err:
        moodle.parse_worksheet(_layout_bytes(cols))
    text = str(err.value)
    assert text.startswith("the worksheet has no column Maximum Grade (it has: Identifier, Full name, Status, Grade, "
                           "Grade can be changed, Last modified (submission), Last modified (grade), Feedback comments)")
    assert "Scale column" not in text and "graded with a scale" not in text


def test_the_grader_reads_its_own_columns_whatever_their_case():
    cols = _layout(("replace", "Maximum Grade", " MAXIMUM grade "), ("replace", "Full name", "full NAME"))
    cells = dict(_CELLS, **{" MAXIMUM grade ": _CELLS["Maximum Grade"], "full NAME": _CELLS["Full name"]})
    sheet = moodle.parse_worksheet(_layout_bytes(cols, cells=cells))
    assert sheet.find(moodle.MAXIMUM) == cols.index(" MAXIMUM grade ")
    assert sheet.find(moodle.FULL_NAME) == 1
    assert sheet.column("Grade") == cols.index("Grade") and sheet.column("grade") == -1


def test_a_locked_grade_is_listed_for_the_marker(tmp_path):
    cells = {c: list(v) for c, v in _CELLS.items()}
    cells["Grade can be changed"][2] = "No"                 # 1004: locked or overridden in the gradebook
    out = str(tmp_path / "out")
    keys = fx.write_cohort(out)
    sheet = tmp_path / "w.csv"
    sheet.write_bytes(_layout_bytes(_BASE, cells=cells))
    outputs.write_outputs(out, keys, RUBRIC, dict(fx.RUN), str(sheet))
    assert outputs.read_run(out)["moodle"]["locked"] == ["Participant 1004"]
    with open(os.path.join(out, "moodle", "unmatched.txt"), encoding="utf-8") as fh:
        text = fh.read()
    assert "(Grade can be changed: No" in text and "  Participant 1004 (Chen Li)" in text
    with open(os.path.join(out, "index.html"), encoding="utf-8") as fh:
        assert 'class="locked">Rows whose grade Moodle will not take' in fh.read()
