import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from handcoach.cli import main
from handcoach.datasets import load_annotation


@pytest.fixture
def clip(person_video, tmp_path):
    """A copy of the rendered person video and its truth annotation."""
    shutil.copy(person_video.path, tmp_path / "person.mkv")
    shutil.copy(person_video.path.with_suffix(".json"), tmp_path / "person.json")
    return tmp_path / "person.mkv"


def test_annotate_by_keys_creates_and_corrects_segments_and_keeps_a_backup(clip, capsys):
    before = (clip.with_suffix(".json")).read_text()
    # truth: positive 35..51, negative 85..102, reward 141..161
    keys = ("right*36 [ "            # frame 36: positive now starts here
            "right*67 5 right*3 e "  # a new neutral 103..106, as the hand leaves
            "right*3 4 x "           # frame 109: a punishment segment started, then cancelled
            "home right*150 3 "      # inside reward, the same gesture: nothing changes
            "2 s q")                 # reward relabelled negative; saved
    assert main(["annotate", str(clip), "--keys", keys]) == 0
    out = capsys.readouterr().out
    assert "saved" in out and "person.json.bak" in out
    ann = load_annotation(clip.with_suffix(".json"))
    assert [(s.start, s.end, s.gesture) for s in ann.segments] == [
        (36, 52, "positive"), (85, 103, "negative"), (103, 107, "neutral"), (141, 162, "negative")]
    # the new segment got the tracker's box on every frame (the hand is in view until frame 106)
    assert all(ann.box_at(i) is not None for i in range(103, 107))
    assert clip.with_name("person.json.bak").read_text() == before
    assert main(["check-clips", str(clip.parent)]) == 0


def test_an_annotation_edited_into_overlap_is_refused_and_left_untouched(clip, capsys):
    path = clip.with_suffix(".json")
    data = json.loads(path.read_text())
    data["segments"][1]["start"] = 40  # now overlaps the positive segment 35..51
    path.write_text(json.dumps(data))
    before = path.read_bytes()
    assert main(["annotate", str(clip), "--keys", "1 e s q"]) == 2
    err = capsys.readouterr().err
    assert "person.json: segments[1]: frames 40..103 overlap segments[0]" in err
    assert "Nothing was changed" in err and "--new" in err
    assert path.read_bytes() == before and not clip.with_name("person.json.bak").exists()
    # --new starts over; the broken file is kept as the backup
    assert main(["annotate", str(clip), "--new", "--no-boxes", "--keys", "right*3 1 right*3 e s"]) == 0
    assert clip.with_name("person.json.bak").read_bytes() == before
    assert [(s.start, s.end) for s in load_annotation(path).segments] == [(3, 7)]


def test_a_video_without_frames_is_a_clear_error(tmp_path, capsys):
    empty = tmp_path / "empty.mkv"
    empty.write_bytes(b"")
    assert main(["annotate", str(empty), "--keys", "q"]) == 2
    assert "empty.mkv: cannot open the video" in capsys.readouterr().err
    folder = tmp_path / "frames"
    folder.mkdir()
    assert main(["annotate", str(folder), "--fps", "10", "--keys", "q"]) == 2
    assert "frame folder holds no numbered frames" in capsys.readouterr().err


@pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals are POSIX")
def test_annotate_in_a_pseudo_terminal_reads_arrow_keys_and_saves(clip):
    import pty

    pid, fd = pty.fork()
    if pid == 0:  # the child: the real command on the pty
        os.execv(sys.executable, [sys.executable, "-m", "handcoach", "annotate", str(clip),
                                  "--new", "--no-boxes", "--no-window"])
    output = b""
    try:
        def read_until(marker, timeout=30.0):
            nonlocal output
            end = time.monotonic() + timeout
            while marker not in output and time.monotonic() < end:
                try:
                    output += os.read(fd, 4096)
                except OSError:
                    break
            assert marker in output, output.decode(errors="replace")[-2000:]

        read_until(b"frame 0/171")
        os.write(fd, b"\x1b[C\x1b[C2")   # right, right, negative starts at 2
        read_until(b"negative starts at 2")
        os.write(fd, b"\x1b[C" * 4 + b"e")
        read_until(b"added negative 2..6")
        os.write(fd, b"s")
        read_until(b"saved")
        os.write(fd, b"q")
        _, status = os.waitpid(pid, 0)
        assert os.WEXITSTATUS(status) == 0
    finally:
        os.close(fd)
    ann = load_annotation(clip.with_suffix(".json"))
    assert [(s.start, s.end, s.gesture) for s in ann.segments] == [(2, 7, "negative")]


def test_frame_cache_gives_every_frame_exactly_in_any_order(person_video):
    from handcoach.gestures.annotate_ui import FrameCache

    frames = person_video.read()
    cache = FrameCache(person_video, size=20)
    for i in (0, 5, 4, 100, 90, 171, 3, 171):
        assert np.array_equal(cache[i], frames[i]), i
    with pytest.raises(IndexError, match="frame 172 does not exist"):
        cache[172]


def test_the_window_view_draws_the_frame_with_a_timeline_bar(person_video):
    from handcoach.gestures.annotate import Annotator
    from handcoach.gestures.annotate_ui import _draw

    a = Annotator(person_video.n_frames, person_video.fps, person_video.frame_size,
                  person_video.annotation)
    a.frame = 40
    a.segments[0].box = (10, 10, 20, 20)
    view = _draw(a, person_video.read()[40])
    assert view.shape == (120 + 24, 160, 3) and view.dtype == np.uint8
