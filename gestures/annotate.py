"""The annotation tool's logic (``handcoach annotate``): a key-driven state machine, no display.

`Annotator` holds the cursor (current frame), the segments being edited and an undo history;
``press(key)`` applies one key, ``tick()`` advances a playing clip by one frame. Displays (the
terminal and the OpenCV window, `handcoach.gestures.annotate_ui`) only draw its state and feed
it keys, so tests drive it with a key sequence. It never holds overlapping segments: an edit
that would overlap is refused with a message; saving validates the annotation with the datasets'
validator before anything is written, and keeps the previous file as ``<stem>.json.bak``.

Keys (names as `parse_keys` reads them; single characters are themselves)::

    right .   next frame          left ,   previous frame
    > <       10 frames on / back      home end  first / last frame     space  play / pause
    1 2 3 4 5 start a positive, negative, reward, punishment, neutral segment here
              (on an existing segment: change its gesture)
    e         end the open segment here (this frame is its last)
    [ ]       move the start / end of the segment here (or of the next / previous one) to here
    x         delete the segment here (or cancel the open one)
    u         undo the last edit
    b         propose the hand box of the segment here (the tracker's)
    i j k l   move that box up / left / down / right (I J K L: 5x farther)
    + -       grow / shrink that box
    s         save            q   quit (twice with unsaved changes)     ?   help
"""
from __future__ import annotations

import copy
import datetime as _dt
import shutil
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from handcoach.datasets import GESTURES, Annotation, Box, Segment, check_against_clip, save_annotation

__all__ = ["KEY_HELP", "EditSegment", "Annotator", "parse_keys", "TrackerBoxes"]

KEY_HELP = textwrap.dedent(__doc__.split("::", 1)[1]).strip("\n")
GESTURE_KEYS = {str(i + 1): g for i, g in enumerate(GESTURES)}
_NAMED = {"space": "space", "comma": ",", "period": ".", "plus": "+", "minus": "-",
          "right": "right", "left": "left", "up": "up", "down": "down", "home": "home",
          "end": "end", "esc": "esc", "enter": "enter", "lbracket": "[", "rbracket": "]"}


def parse_keys(text: str) -> list[str]:
    """A scripted key sequence: whitespace-separated keys, ``KEY*N`` repeats a key.

    Examples
    --------
    >>> parse_keys("right*3 1 e s")
    ['right', 'right', 'right', '1', 'e', 's']
    """
    keys = []
    for token in str(text).split():
        name, _, count = token.rpartition("*") if "*" in token[1:] else (token, "", "1")
        try:
            n = int(count)
        except ValueError:
            raise ValueError(f"--keys: bad repeat count in {token!r}; write KEY*N, e.g. right*10.") from None
        key = _NAMED.get(name.lower(), name) if len(name) > 1 else name
        if len(key) > 1 and key not in _NAMED.values():
            raise ValueError(f"--keys: unknown key {name!r} in {token!r}; use single characters or "
                             f"one of {', '.join(sorted(_NAMED))}.")
        if n < 0:
            raise ValueError(f"--keys: negative repeat count in {token!r}.")
        keys.extend([key] * n)
    return keys


@dataclass
class EditSegment:
    """A segment being edited: frames ``start .. end - 1``, its gesture and hand box."""

    start: int
    end: int
    gesture: str
    box: tuple[int, int, int, int] | None = None
    box_source: str | None = None
    """"file" (the loaded per-frame boxes are kept), "tracker" or "user" (one box for all
    frames of the segment), None (no box)."""


class Annotator:
    """Key-driven editing of one clip's segments and boxes.

    Parameters
    ----------
    n_frames : int
    fps : float
    frame_size : (width, height)
    annotation : Annotation, optional
        The clip's current annotation (its segments, boxes and meta are the starting point).
    propose_box : callable ``(start, end) -> (x, y, w, h) or None``, optional
        The tracker's box for a frame range (`TrackerBoxes.propose`); called when a segment is
        closed and on ``b``.
    path : path, optional
        The annotation file ``s`` saves to.
    """

    def __init__(self, n_frames: int, fps: float, frame_size, annotation: Annotation | None = None,
                 propose_box=None, path=None):
        if n_frames < 1:
            raise ValueError(f"{path or 'the clip'}: the clip has no frames; nothing to annotate.")
        self.n_frames = int(n_frames)
        self.fps = float(fps)
        self.frame_size = (int(frame_size[0]), int(frame_size[1]))
        self.propose_box = propose_box
        self.path = Path(path) if path is not None else None
        self.meta = dict(annotation.meta) if annotation is not None else {}
        self._file_boxes = {b.frame: b for b in annotation.boxes} if annotation is not None else {}
        self.segments: list[EditSegment] = []
        for s in (annotation.segments if annotation is not None else ()):
            boxes = [self._file_boxes[i].as_xywh() for i in range(s.start, s.end)
                     if i in self._file_boxes]
            box = tuple(int(v) for v in np.median(np.array(boxes), axis=0).round()) if boxes else None
            self.segments.append(EditSegment(s.start, s.end, s.gesture, box,
                                             "file" if boxes else None))
        self.frame = 0
        self.playing = False
        self.open: tuple[str, int] | None = None
        self.message = ""
        self.dirty = False
        self.done = False
        self.discarded = False
        """True when the user confirmed quitting without saving."""
        self.backup: Path | None = None
        self._history: list = []
        self._quit_armed = False

    # --- queries ---------------------------------------------------------------------------

    def index_at(self, frame: int) -> int | None:
        """Index of the segment holding ``frame``, or None."""
        for k, s in enumerate(self.segments):
            if s.start <= frame < s.end:
                return k
        return None

    @property
    def current(self) -> EditSegment | None:
        """The segment under the cursor."""
        k = self.index_at(self.frame)
        return None if k is None else self.segments[k]

    def status(self) -> str:
        """One line: cursor, segment here, open segment, box, last message."""
        parts = [f"frame {self.frame}/{self.n_frames - 1} ({self.frame / self.fps:.2f} s)"]
        k = self.index_at(self.frame)
        if k is not None:
            s = self.segments[k]
            box = "" if s.box is None else f" box {','.join(map(str, s.box))} ({s.box_source})"
            parts.append(f"segment {k}: {s.gesture} {s.start}..{s.end - 1}{box}")
        else:
            parts.append("no gesture")
        if self.open is not None:
            parts.append(f"open: {self.open[0]} from {self.open[1]}")
        if self.playing:
            parts.append("playing")
        if self.dirty:
            parts.append("unsaved")
        line = "  ".join(parts)
        return f"{line}  | {self.message}" if self.message else line

    # --- editing ---------------------------------------------------------------------------

    def _checkpoint(self):
        self._history.append((copy.deepcopy(self.segments), self.open))
        self.dirty = True

    def _overlaps(self, start, end, skip=None):
        for k, s in enumerate(self.segments):
            if k != skip and start < s.end and s.start < end:
                return k
        return None

    def _refuse(self, k, what):
        s = self.segments[k]
        self.message = (f"{what} would overlap segment {k} ({s.gesture} {s.start}..{s.end - 1}); "
                        "not changed.")

    def _add(self, start, end, gesture) -> bool:
        if end <= start:
            self.message = f"a segment must end after it starts (start {start}, end {end - 1})."
            return False
        k = self._overlaps(start, end)
        if k is not None:
            self._refuse(k, f"{gesture} {start}..{end - 1}")
            return False
        self._checkpoint()
        seg = EditSegment(start, end, gesture)
        self.segments.append(seg)
        self.segments.sort(key=lambda s: s.start)
        self._propose(seg)
        self.message = f"added {gesture} {start}..{end - 1}."
        return True

    def _propose(self, seg, force=False):
        if self.propose_box is None or (seg.box is not None and not force):
            return
        box = self.propose_box(seg.start, seg.end)
        if box is None:
            self.message = "the tracker found no hand in this segment; draw or nudge a box."
            return
        seg.box, seg.box_source = self._clamp(box), "tracker"

    def _clamp(self, box):
        W, H = self.frame_size
        x, y, w, h = (int(round(v)) for v in box)
        w, h = min(max(w, 2), W), min(max(h, 2), H)
        return (min(max(x, 0), W - w), min(max(y, 0), H - h), w, h)

    def set_box(self, box) -> None:
        """Set the box of the segment under the cursor (a box drawn with the mouse)."""
        seg = self.current
        if seg is None:
            self.message = "no segment here to put a box on."
            return
        self._checkpoint()
        seg.box, seg.box_source = self._clamp(box), "user"

    def _nudge(self, dx=0, dy=0, scale=1.0):
        seg = self.current
        if seg is None:
            self.message = "no segment here: move into one to edit its box."
            return
        if seg.box is None:
            self._propose(seg)
            if seg.box is None:
                W, H = self.frame_size
                seg.box, seg.box_source = (W // 4, H // 4, W // 2, H // 2), "user"
        self._checkpoint()
        x, y, w, h = seg.box
        if scale != 1.0:
            nw, nh = w * scale, h * scale
            x, y, w, h = x - (nw - w) / 2, y - (nh - h) / 2, nw, nh
        seg.box, seg.box_source = self._clamp((x + dx, y + dy, w, h)), "user"

    def _goto(self, frame):
        self.frame = min(max(int(frame), 0), self.n_frames - 1)

    def tick(self) -> None:
        """Advance a playing clip by one frame (stops at the last)."""
        if self.playing:
            if self.frame >= self.n_frames - 1:
                self.playing = False
            else:
                self.frame += 1

    def press(self, key: str) -> None:
        """Apply one key (see the module docstring)."""
        self.message = ""
        if key != "q":
            self._quit_armed = False
        f = self.frame
        step = {"right": 1, ".": 1, "left": -1, ",": -1, ">": 10, "<": -10}
        if key in step:
            self._goto(f + step[key])
        elif key == "home":
            self._goto(0)
        elif key == "end":
            self._goto(self.n_frames - 1)
        elif key == "space":
            self.playing = not self.playing
        elif key in GESTURE_KEYS:
            self._gesture_key(GESTURE_KEYS[key])
        elif key == "e":
            if self.open is None:
                self.message = "no open segment to end (start one with 1-5)."
            else:
                g, start = self.open
                if self._add(start, f + 1, g):
                    self.open = None
        elif key in ("[", "]"):
            self._move_edge(key)
        elif key == "x":
            if self.open is not None:
                self._checkpoint()
                self.message = f"cancelled the open {self.open[0]} segment."
                self.open = None
            elif (k := self.index_at(f)) is not None:
                self._checkpoint()
                s = self.segments.pop(k)
                self.message = f"deleted {s.gesture} {s.start}..{s.end - 1}."
            else:
                self.message = "no segment here to delete."
        elif key == "u":
            if self._history:
                self.segments, self.open = self._history.pop()
                self.message = "undone."
            else:
                self.message = "nothing to undo."
        elif key == "b":
            seg = self.current
            if seg is None:
                self.message = "no segment here to propose a box for."
            elif self.propose_box is None:
                self.message = "no tracker available for box proposals."
            else:
                self._checkpoint()
                self._propose(seg, force=True)
        elif len(key) == 1 and key in "ijklIJKL":
            d = 10 if key.isupper() else 2
            dx, dy = {"i": (0, -d), "k": (0, d), "j": (-d, 0), "l": (d, 0)}[key.lower()]
            self._nudge(dx, dy)
        elif key in ("+", "="):
            self._nudge(scale=1.1)
        elif key == "-":
            self._nudge(scale=1 / 1.1)
        elif key == "s":
            self.save()
        elif key in ("q", "esc"):
            if self.dirty and not self._quit_armed:
                self._quit_armed = True
                self.message = "unsaved changes: s saves, q again quits without saving."
            else:
                self.discarded = self.dirty
                self.done = True
        elif key == "?":
            self.message = "keys: " + " | ".join(line.strip() for line in KEY_HELP.splitlines())
        else:
            self.message = f"unknown key {key!r} (? shows the keys)."

    def _gesture_key(self, gesture):
        f = self.frame
        k = self.index_at(f)
        if self.open is not None:
            g, start = self.open
            if f <= start:
                self.message = f"the open {g} segment starts at {start}; move past it first."
                return
            if not self._add(start, f, g):
                return
            self.open = (gesture, f)
            self.message += f" {gesture} starts at {f}."
        elif k is not None:
            s = self.segments[k]
            if s.gesture != gesture:
                self._checkpoint()
                self.message = f"segment {k}: {s.gesture} -> {gesture}."
                s.gesture = gesture
        else:
            self._checkpoint()
            self.open = (gesture, f)
            self.message = f"{gesture} starts at {f}; e ends it."

    def _move_edge(self, key):
        f = self.frame
        k = self.index_at(f)
        if key == "[":
            if k is None:
                later = [j for j, s in enumerate(self.segments) if s.start > f]
                k = later[0] if later else None
            if k is None:
                self.message = "no segment here or after to move the start of."
                return
            s = self.segments[k]
            start, end = f, s.end
        else:
            if k is None:
                earlier = [j for j, s in enumerate(self.segments) if s.end <= f]
                k = earlier[-1] if earlier else None
            if k is None:
                self.message = "no segment here or before to move the end of."
                return
            s = self.segments[k]
            start, end = s.start, f + 1
        j = self._overlaps(start, end, skip=k)
        if j is not None:
            self._refuse(j, f"{s.gesture} {start}..{end - 1}")
            return
        self._checkpoint()
        s.start, s.end = start, end
        self.message = f"segment {k}: {s.gesture} {start}..{end - 1}."

    # --- output ----------------------------------------------------------------------------

    def to_annotation(self) -> Annotation:
        """The annotation as edited, validated by the datasets' validator.

        Raises
        ------
        ClipError
            Naming the field, if the edit broke the format (it cannot, by construction; this
            is the door check before anything is written).
        """
        boxes = dict(self._file_boxes)
        for s in self.segments:
            if s.box is not None and s.box_source in ("tracker", "user"):
                for i in range(s.start, s.end):
                    boxes[i] = Box(i, *s.box)
        meta = {**self.meta, "annotated_by": "handcoach annotate",
                "annotated_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")}
        ann = Annotation(1, self.fps, self.frame_size,
                         tuple(Segment(s.start, s.end, s.gesture) for s in self.segments),
                         tuple(b for _, b in sorted(boxes.items())), meta)
        ann = Annotation.from_dict(ann.to_dict(), self.path)
        check_against_clip(ann, self.n_frames, self.frame_size, self.path)
        return ann

    def save(self, path=None) -> Path | None:
        """Validate, back up the file as it was when this session started, write atomically.

        Returns the path written, or None (with ``message`` saying why) when validation failed
        or no path is known; nothing is written then.
        """
        path = Path(path) if path is not None else self.path
        if path is None:
            self.message = "no annotation path to save to."
            return None
        if self.open is not None:
            self.message = (f"the {self.open[0]} segment from {self.open[1]} is still open: end it "
                            "(e) or cancel it (x) before saving.")
            return None
        try:
            ann = self.to_annotation()
        except ValueError as exc:
            self.message = f"not saved: {exc}"
            return None
        if self.backup is None and path.exists():
            self.backup = path.with_name(path.name + ".bak")
            shutil.copy2(path, self.backup)
        save_annotation(path, ann)
        self.dirty = False
        self.message = f"saved {path}" + (f" (previous file: {self.backup.name})" if self.backup else "")
        return path


class TrackerBoxes:
    """The recogniser's tracker run once over a clip: box proposals for frame ranges.

    Parameters
    ----------
    frames : callable returning an iterator of ``(index, t, frame)``
        E.g. ``clip.frames``; consumed on the first proposal only.
    frame_size : (width, height)
    config : RecognizerConfig, optional
        The `HandFinder` settings.
    """

    def __init__(self, frames, frame_size, config=None, progress=None):
        self._frames = frames
        self.frame_size = frame_size
        self.config = config
        self.progress = progress
        self.boxes: list | None = None

    def run(self) -> list:
        from handcoach.gestures.pipeline import HandFinder

        if self.boxes is None:
            finder = HandFinder(self.config)
            self.boxes = [finder(frame, t).box for _, t, frame in self._frames()]
        return self.boxes

    def propose(self, start: int, end: int):
        """Median of the tracked boxes over frames ``start .. end - 1``, or None."""
        boxes = [b for b in self.run()[start:end] if b is not None]
        if not boxes:
            return None
        x, y, w, h = np.median(np.array(boxes), axis=0)
        W, H = self.frame_size
        x0, y0 = max(0.0, x), max(0.0, y)
        x1, y1 = min(float(W), x + w), min(float(H), y + h)
        if x1 - x0 < 2 or y1 - y0 < 2:
            return None
        return (int(round(x0)), int(round(y0)), int(round(x1 - x0)), int(round(y1 - y0)))
