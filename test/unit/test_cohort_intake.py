"""cw1.cohort intake: who is who in a cohort folder, and safe unpacking (no ROS, no master).

Archives are written by the tests themselves, hostile ones included: names that climb out or are
absolute, links out, a zip bomb, too many members, a damaged and an encrypted-looking archive,
archives nested two levels.  Nothing outside the staging folder may appear, and the cohort
folder must be unchanged.
"""
import io
import os
import stat
import tarfile
import zipfile

import pytest

from cw1.cohort import students as st
from cw1.cohort import unpack
from cw1.cohort.cache import content_digest


def tree(root):
    """{relative path: bytes or '->target' or '/'} of a folder."""
    out = {}
    for here, dirs, files in os.walk(root):
        for name in dirs + files:
            path = os.path.join(here, name)
            rel = os.path.relpath(path, root)
            if os.path.islink(path):
                out[rel] = "->" + os.readlink(path)
            elif os.path.isdir(path):
                out[rel] = "/"
            else:
                with open(path, "rb") as fh:
                    out[rel] = fh.read()
    return out


def write_zip(path, entries, unix_modes=None):
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in entries.items():
            info = zipfile.ZipInfo(name)
            if unix_modes and name in unix_modes:
                info.create_system = 3
                info.external_attr = unix_modes[name] << 16
            zf.writestr(info, data)


# ---------------------------------------------------------------------------- student keys

@pytest.mark.parametrize("entry,is_dir,expected", [
    ("Full Name_123456_assignsubmission_file_", True, ("123456", "Full Name", True)),
    ("Anne-Marie  O'Neil_7_assignsubmission_file_", True, ("7", "Anne-Marie O'Neil", True)),
    ("Bo Li_42_assignsubmission_file_cw1.zip", False, ("42", "Bo Li", True)),
    ("alice.tar.gz", False, ("alice", "", False)),
    ("bob.zip", False, ("bob", "", False)),
    ("carol", True, ("carol", "", False)),
    ("dave smith (late).tgz", False, ("dave_smith_late", "", False)),
])
def test_entry_names(entry, is_dir, expected):
    assert st.parse_entry_name(entry, is_dir) == expected


@pytest.mark.parametrize("bad", ["", "..", "...", "_", "(  )"])
def test_unusable_keys(bad):
    with pytest.raises(ValueError, match="no usable student key"):
        st.safe_key(bad)


def test_list_students(tmp_path):
    d = tmp_path / "cohort"
    d.mkdir()
    (d / "Full Name_123456_assignsubmission_file_").mkdir()
    (d / "Bo Li_42_assignsubmission_file_cw1.zip").write_bytes(b"zip")
    (d / "Bo Li_42_assignsubmission_file_notes.txt").write_text("notes")     # flat export: one student
    (d / "alice.tar.gz").write_bytes(b"tar")
    (d / "grades.csv").write_text("x")                                        # not a submission
    (d / ".DS_Store").write_text("x")
    students, skipped = st.list_students(str(d))
    assert [s.key for s in students] == ["123456", "42", "alice"]
    assert students[1].name == "Bo Li" and len(students[1].sources) == 2 and students[1].moodle
    assert students[1].file_names() == ["cw1.zip", "notes.txt"]
    assert students[2].name == "" and students[2].file_names() == [""]
    assert skipped == ["grades.csv"]


def test_two_entries_with_one_key_are_an_error(tmp_path):
    d = tmp_path / "cohort"
    d.mkdir()
    (d / "alice").mkdir()
    (d / "alice.zip").write_bytes(b"x")
    with pytest.raises(ValueError, match="give the student key alice: alice and alice.zip"):
        st.list_students(str(d))
    with pytest.raises(ValueError, match="does not exist"):
        st.list_students(str(tmp_path / "nope"))


def test_student_from_path(tmp_path):
    (tmp_path / "Ann Bee_9_assignsubmission_file_").mkdir()
    s = st.student_from_path(str(tmp_path / "Ann Bee_9_assignsubmission_file_"))
    assert (s.key, s.name) == ("9", "Ann Bee")
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(ValueError, match="neither a folder nor an archive"):
        st.student_from_path(str(tmp_path / "notes.txt"))


# ---------------------------------------------------------------------------- member names

@pytest.mark.parametrize("name,expected", [
    ("a/b.py", "a/b.py"), ("./a//b.py", "a/b.py"), ("a\\b\\c.py", "a/b/c.py"), ("dir/", "dir"),
    ("../x", None), ("a/../../x", None), ("/etc/passwd", None), ("C:\\x", None), ("c:/x", None),
    ("a\0b", None), ("..\\x", None),
])
def test_member_names(name, expected):
    assert unpack.safe_member_path(name) == expected


# ---------------------------------------------------------------------------- unpacking

def test_zip_from_windows_loses_nothing_but_run_bits(tmp_path):
    z = tmp_path / "cw1.zip"
    write_zip(z, {"ws\\src\\cw1q4\\package.xml": b"<name>cw1q4</name>", "ws/src/cw1q4/src/n.py": b"#!x\r\n"},
              unix_modes={"ws/src/cw1q4/src/n.py": stat.S_IFREG | 0o755})
    advice = unpack.stage([str(z)], str(tmp_path / "out"))
    assert advice == []
    got = tree(tmp_path / "out")
    assert got["cw1/ws/src/cw1q4/package.xml"] == b"<name>cw1q4</name>"
    assert os.stat(tmp_path / "out/cw1/ws/src/cw1q4/src/n.py").st_mode & 0o777 == 0o755
    assert os.stat(tmp_path / "out/cw1/ws/src/cw1q4/package.xml").st_mode & 0o777 == 0o644


def test_traversal_and_absolute_names_are_skipped(tmp_path):
    z = tmp_path / "evil.zip"
    write_zip(z, {"../escape.txt": b"x", "/abs.txt": b"x", "ok/../../escape2.txt": b"x", "good.txt": b"ok"})
    advice = unpack.stage([str(z)], str(tmp_path / "out"))
    assert tree(tmp_path / "out") == {"evil": "/", "evil/good.txt": b"ok"}
    assert len(advice) == 3 and all("points outside the submission" in a for a in advice)
    assert not (tmp_path / "escape.txt").exists() and not (tmp_path / "escape2.txt").exists()


def test_tar_links_out_are_skipped_and_links_in_kept(tmp_path):
    t = tmp_path / "s.tar.gz"
    with tarfile.open(t, "w:gz") as tf:
        for name, data in (("pkg/a.py", b"a"),):
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tf.addfile(info, io.BytesIO(data))
        for name, target in (("pkg/in", "a.py"), ("pkg/out", "../../../etc/passwd"), ("pkg/abs", "/etc/passwd")):
            info = tarfile.TarInfo(name)
            info.type = tarfile.SYMTYPE
            info.linkname = target
            tf.addfile(info)
        info = tarfile.TarInfo("pkg/hard")
        info.type = tarfile.LNKTYPE
        info.linkname = "pkg/a.py"
        tf.addfile(info)
        info = tarfile.TarInfo("pkg/hard_out")
        info.type = tarfile.LNKTYPE
        info.linkname = "/etc/passwd"
        tf.addfile(info)
        info = tarfile.TarInfo("pkg/fifo")
        info.type = tarfile.FIFOTYPE
        tf.addfile(info)
        info = tarfile.TarInfo("../up.txt")
        info.size = 1
        tf.addfile(info, io.BytesIO(b"x"))
    advice = unpack.stage([str(t)], str(tmp_path / "out"))
    got = tree(tmp_path / "out")
    assert got["s/pkg/in"] == "->a.py" and got["s/pkg/hard"] == b"a"
    for name in ("s/pkg/out", "s/pkg/abs", "s/pkg/hard_out", "s/pkg/fifo"):
        assert name not in got
    assert not (tmp_path / "up.txt").exists()
    assert len(advice) == 5, advice


def test_zip_symlinks_are_skipped(tmp_path):
    z = tmp_path / "l.zip"
    write_zip(z, {"link": b"/etc/passwd", "f.txt": b"f"}, unix_modes={"link": stat.S_IFLNK | 0o777})
    advice = unpack.stage([str(z)], str(tmp_path / "out"))
    assert tree(tmp_path / "out") == {"l": "/", "l/f.txt": b"f"}
    assert "symbolic link link was skipped" in advice[0]


def test_zip_bomb_stops_at_the_limit(tmp_path):
    z = tmp_path / "bomb.zip"
    with zipfile.ZipFile(z, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("zeros.bin", b"\0" * (3 * 1024 * 1024))       # 3 MB of zeros, a few kB packed
    assert z.stat().st_size < 20000
    limits = unpack.Limits(max_bytes=2 * 1024 * 1024, max_file_bytes=1024 * 1024)
    with pytest.raises(unpack.IntakeError, match="zeros.bin unpacks to more than 1 MB"):
        unpack.stage([str(z)], str(tmp_path / "out"), limits)
    limits = unpack.Limits(max_bytes=2 * 1024 * 1024, max_file_bytes=8 * 1024 * 1024)
    with pytest.raises(unpack.IntakeError, match="more than 2 MB in all"):
        unpack.stage([str(z)], str(tmp_path / "out2"), limits)


def test_too_many_members(tmp_path):
    z = tmp_path / "many.zip"
    write_zip(z, {"f%d" % i: b"" for i in range(30)})
    with pytest.raises(unpack.IntakeError, match="more than 20 files and folders"):
        unpack.stage([str(z)], str(tmp_path / "out"), unpack.Limits(max_files=20))


def test_damaged_archives(tmp_path):
    (tmp_path / "bad.zip").write_bytes(b"PK\3\4 not really")
    with pytest.raises(unpack.IntakeError, match="not a readable zip archive"):
        unpack.stage([str(tmp_path / "bad.zip")], str(tmp_path / "o1"))
    (tmp_path / "bad.tar.gz").write_bytes(b"\x1f\x8b broken")
    with pytest.raises(unpack.IntakeError, match="bad.tar.gz"):
        unpack.stage([str(tmp_path / "bad.tar.gz")], str(tmp_path / "o2"))


def test_nested_archives_one_level(tmp_path):
    inner2 = tmp_path / "deep.zip"
    write_zip(inner2, {"x.txt": b"deep"})
    inner = tmp_path / "inner.zip"
    write_zip(inner, {"pkg/package.xml": b"<name>p</name>", "deep.zip": inner2.read_bytes()})
    outer = tmp_path / "outer.tar.gz"
    with tarfile.open(outer, "w:gz") as tf:
        tf.add(inner, arcname="sub/inner.zip")
    advice = unpack.stage([str(outer)], str(tmp_path / "out"))
    got = tree(tmp_path / "out")
    assert got["outer/sub/inner/pkg/package.xml"] == b"<name>p</name>"
    assert "outer/sub/inner/deep.zip" in got and "outer/sub/inner/deep" not in got
    assert advice == ["outer/sub/inner/deep.zip: an archive nested more than one level deep, not unpacked"]


def test_folder_with_archive_and_links(tmp_path):
    src = tmp_path / "Ann Bee_9_assignsubmission_file_"
    src.mkdir()
    write_zip(src / "cw1.zip", {"cw1q5/package.xml": b"<name>cw1q5</name>"})
    (src / "notes.txt").write_text("n")
    os.symlink("notes.txt", src / "inside")
    os.symlink("/etc/passwd", src / "outside")
    os.symlink("../../..", src / "up")
    before = content_digest([str(src)])
    advice = unpack.stage([str(src)], str(tmp_path / "out"))
    got = tree(tmp_path / "out")
    assert got["cw1/cw1q5/package.xml"] == b"<name>cw1q5</name>" and "cw1.zip" not in got
    assert got["inside"] == "->notes.txt" and "outside" not in got and "up" not in got
    assert len(advice) == 2
    assert content_digest([str(src)]) == before                         # the cohort is unchanged
    assert (src / "cw1.zip").exists()


def test_moodle_flat_file_names(tmp_path):
    f = tmp_path / "Bo Li_42_assignsubmission_file_cw1q4_node.py"
    f.write_text("print(1)\n")
    unpack.stage([str(f)], str(tmp_path / "out"), names=["cw1q4_node.py"])
    assert tree(tmp_path / "out") == {"cw1q4_node.py": b"print(1)\n"}


def test_limits_are_validated():
    with pytest.raises(ValueError, match="max_files must be a positive integer"):
        unpack.Limits(max_files=0)


def test_content_digest_sees_every_change(tmp_path):
    d = tmp_path / "s"
    (d / "a").mkdir(parents=True)
    (d / "a" / "f.py").write_text("x")
    base = content_digest([str(d)])
    assert content_digest([str(d)]) == base
    os.chmod(d / "a" / "f.py", 0o755)
    assert content_digest([str(d)]) != base
    os.chmod(d / "a" / "f.py", 0o644)
    (d / "a" / "f.py").write_text("y")
    changed = content_digest([str(d)])
    assert changed != base
    os.rename(d / "a" / "f.py", d / "a" / "g.py")
    assert content_digest([str(d)]) != changed


# ---------------------------------------------------------------------------- Moodle's download zip

def _submission_zip():
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("cw1/cw1q4/package.xml", "<package/>")
        zf.writestr("cw1/cw1q4/src/cw1q4_node.py", "#!/usr/bin/env python3\nprint('q4')\n")
    return buf.getvalue()


#: A cohort as Moodle's "Download all submissions" gives it: {student folder: {path: bytes}}.
DOWNLOAD = {
    "Ann Lee_1001_assignsubmission_file": {"cw1.zip": _submission_zip()},                 # Moodle 4.1 on
    "Seán O'Brien_1002_assignsubmission_file_": {"cw1/cw1q5/package.xml": b"<package/>",  # before 4.1
                                                  "cw1/cw1q5/src/cw1q5b_node.py": b"print('5b')\n"},
    "Lab A-Chen Li_1004_assignsubmission_file": {"cw1q4.zip": _submission_zip(), "notes.txt": b"my notes"},
    "Lab A-Chen Li_1004_assignsubmission_onlinetext": {"onlinetext.html": b"<p>see the zip</p>"},
}


def _download_zip(path, layout, extra=None):
    """Write DOWNLOAD as Moodle writes it: 'folders' (a folder per submission and plugin) or 'flat'
    (Download submissions in folders off: every file at the top, <Full name>_<id>_assignsubmission_
    <plugin>_<file>)."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for folder, files in DOWNLOAD.items():
            for rel, data in files.items():
                if layout == "folders":
                    zf.writestr("%s/%s" % (folder, rel), data)
                else:
                    zf.writestr("%s_%s" % (folder.rstrip("_"), rel.replace("/", "_")), data)
        for name, data in (extra or {}).items():
            zf.writestr(name, data)


def _unzipped(tmp_path, layout):
    """The cohort folder the same download unzips to."""
    folder = tmp_path / ("unzipped_" + layout)
    zpath = tmp_path / ("plain_%s.zip" % layout)
    _download_zip(str(zpath), layout)
    with zipfile.ZipFile(str(zpath)) as zf:
        zf.extractall(str(folder))
    return str(folder)


@pytest.mark.parametrize("layout", ["folders", "flat"])
def test_a_download_zip_gives_the_students_of_the_folder_it_unzips_to(tmp_path, layout):
    zpath = tmp_path / "submissions.zip"
    _download_zip(str(zpath), layout, extra={"__MACOSX/._x": b"x", "index.txt": b"not a submission"})
    students, skipped = unpack.list_download(str(zpath), str(tmp_path / "staged"))
    folder_students, folder_skipped = st.list_students(_unzipped(tmp_path, layout))
    assert [(s.key, s.name, s.moodle, s.intake_error) for s in students] == \
        [(s.key, s.name, s.moodle, "") for s in folder_students] == \
        [("1001", "Ann Lee", True, ""), ("1002", "Seán O'Brien", True, ""), ("1004", "Lab A-Chen Li", True, "")]
    assert skipped == ["index.txt"] and folder_skipped == []
    for mine, theirs in zip(students, folder_students):
        assert [os.path.basename(p) for p in mine.sources] == [os.path.basename(p) for p in theirs.sources]
        a, b = tmp_path / ("a" + mine.key), tmp_path / ("b" + mine.key)
        assert unpack.stage(mine.sources, str(a), names=mine.file_names()) == \
            unpack.stage(theirs.sources, str(b), names=theirs.file_names())
        assert tree(str(a)) == tree(str(b)) and tree(str(a))
    assert len(students[2].sources) == (2 if layout == "folders" else 3)        # the online text with the files


def test_a_download_entry_past_the_limits_is_refused_alone(tmp_path):
    zpath = tmp_path / "submissions.zip"
    with zipfile.ZipFile(str(zpath), "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("Ann Lee_1001_assignsubmission_file/cw1/a.py", "x = 1\n")
        zf.writestr("Bob Bomb_1002_assignsubmission_file/big.bin", b"\0" * (3 * 1024 * 1024))   # deflates to KBs
        zf.writestr("Bob Bomb_1002_assignsubmission_onlinetext/onlinetext.html", "<p>hi</p>")
        zf.writestr("Cy Many_1003_assignsubmission_file_a.py", "a\n")                           # flat, two files
        zf.writestr("Cy Many_1003_assignsubmission_file_b.py", "b\n")
        zf.writestr("../escape.txt", "out")
    limits = unpack.Limits(max_files=1, max_bytes=2 * 1024 * 1024, max_file_bytes=2 * 1024 * 1024)
    students, _ = unpack.list_download(str(zpath), str(tmp_path / "staged"), limits)
    why = {s.key: s.intake_error for s in students}
    assert why["1001"] == ""
    assert why["1002"] == ("submissions.zip: Bob Bomb_1002_assignsubmission_file/big.bin unpacks to more than 2 MB "
                           "(a limit of the grader)")
    assert why["1003"] == "the submission holds more than 1 files and folders (a limit of the grader)"
    staged = tree(str(tmp_path / "staged"))
    assert staged["Bob Bomb_1002_assignsubmission_file"] == "/" and \
        not any(k.startswith("Bob Bomb_1002_assignsubmission_file/") for k in staged)
    assert staged["Cy Many_1003_assignsubmission_file_a.py"] == b"" == staged["Cy Many_1003_assignsubmission_file_b.py"]
    assert not os.path.exists(str(tmp_path / "escape.txt")) and "escape.txt" not in staged


def test_a_damaged_download_zip_is_named(tmp_path):
    zpath = tmp_path / "submissions.zip"
    zpath.write_bytes(b"PK\x03\x04 not really")
    with pytest.raises(ValueError, match="submissions.zip is not a readable zip archive"):
        unpack.list_download(str(zpath), str(tmp_path / "staged"))
