"""Live keyboard teaching: key parsing, held keys from key repeats, and the UI through a pty."""
import json
import os
import select
import sys
import time

import pytest

from handcoach.learning.keyboard_ui import KeyHold, parse_keys


def test_terminal_bytes_become_key_names():
    assert parse_keys(b"\x1b[A\x1b[B\x1b[C\x1b[D") == (["up", "down", "right", "left"], b"")
    assert parse_keys(b"\x1bOC") == (["right"], b"")             # application cursor mode
    assert parse_keys(b"r+p- qQ") == (["r", "+", "p", "-", "pause", "quit", "quit"], b"")
    assert parse_keys(b"x\x1b[1;5C") == (["right"], b"")         # Ctrl+arrow: still an arrow
    assert parse_keys(b"r\x1b[") == (["r"], b"\x1b[")             # an unfinished sequence waits


def test_a_key_is_held_while_repeats_come_at_most_hold_s_apart():
    h = KeyHold(hold_s=0.15)
    for t in (1.00, 1.04, 1.08, 1.12):                 # key repeat at 25 per second
        h.press("right", t)
    assert h.held(1.20) == "right"
    assert h.held(1.28) is None                        # 0.16 s after the last repeat
    h.press("left", 1.30)
    assert h.held(1.31) == "left"
    h.press("up", 1.32)                                # another key ends the hold at once
    assert h.held(1.33) == "up"


def test_a_tap_shorter_than_a_step_still_counts_for_that_step():
    h = KeyHold(hold_s=0.05)
    h.press("r", 0.02)
    assert h.step(0.0, 0.2) == "r"                     # released (0.05 s) before the step ended
    assert h.step(0.2, 0.4) is None


def test_first_hold_bridges_the_initial_repeat_delay():
    h = KeyHold(hold_s=0.15, first_hold_s=0.5)
    h.press("down", 0.0)
    assert h.held(0.45) == "down"                      # still waiting for the first repeat
    h.press("down", 0.5)
    assert h.held(0.70) is None                        # repeats now: back to 0.15 s
    with pytest.raises(ValueError, match="first_hold_s"):
        KeyHold(hold_s=0.2, first_hold_s=0.1)


def _spawn_teach(out, extra=()):
    import pty

    pid, fd = pty.fork()
    if pid == 0:  # the child: the CLI in the pseudo-terminal
        os.environ["DISPLAY"] = ""
        os.environ.pop("WAYLAND_DISPLAY", None)
        os.execv(sys.executable, [sys.executable, "-m", "handcoach", "teach", "--keyboard",
                                  "--env", "cartpole", "--learner", "coach", "--max-steps", "60",
                                  "--out", str(out), *extra])
    return pid, fd


def _pump(fd, seconds, sink):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        r, _, _ = select.select([fd], [], [], 0.01)
        if r:
            try:
                data = os.read(fd, 4096)
            except OSError:
                return
            if not data:
                return
            sink.append(data)


def _wait_for(fd, text, sink, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        _pump(fd, 0.05, sink)
        if text in b"".join(sink):
            return
    raise AssertionError(f"{text!r} never appeared; output so far: {b''.join(sink)[-500:]!r}")


@pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals are POSIX")
def test_keyboard_session_driven_by_keystrokes_through_a_pty(tmp_path):
    out = tmp_path / "kb"
    pid, fd = _spawn_teach(out)
    sink = []
    try:
        _wait_for(fd, b"[running]", sink)               # the terminal view is up
        # Each hold lasts longer than an episode and its reset (1.2 s + 1 s), so part of it
        # falls inside an episode whatever the timing.
        for _ in range(60):                              # hold "right": repeats 40 ms apart
            os.write(fd, b"\x1b[C")
            _pump(fd, 0.04, sink)
        _pump(fd, 0.3, sink)
        os.write(fd, b" ")                               # pause ...
        _wait_for(fd, b"PAUSED", sink, timeout=10)
        _pump(fd, 0.4, sink)
        os.write(fd, b" ")                               # ... and resume
        _pump(fd, 0.3, sink)
        for _ in range(60):                              # hold "left"
            os.write(fd, b"\x1b[D")
            _pump(fd, 0.04, sink)
        _pump(fd, 0.3, sink)
        os.write(fd, b"q")
        _pump(fd, 10.0, sink)
    finally:
        _, status = os.waitpid(pid, 0)
        os.close(fd)
    text = b"".join(sink).decode(errors="replace")
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) in (0, 1), text[-800:]
    assert "session stopped: quit key pressed" in text
    assert "state   x=" in text and "action" in text and "feedback" in text
    events = [json.loads(ln) for ln in (out / "events.jsonl").read_text().splitlines()]
    values = [e["value"] for e in events]
    assert {e["source"] for e in events} == {"keyboard"} and {e["kind"] for e in events} == {"correction"}
    # a held key is feedback at every step: runs of consecutive steps, "more" then "less"
    assert values and values[0] == 1 and -1 in values
    steps = [e["step"] for e in events if e["value"] == 1 and e["episode"] == events[0]["episode"]]
    assert len(steps) >= 10 and steps == list(range(steps[0], steps[0] + len(steps)))
