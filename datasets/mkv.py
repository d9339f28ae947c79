"""Make FFmpeg's Matroska output reproducible: same frames -> same bytes.

FFmpeg's muxer draws a random SegmentUID and TrackUID for every file unless the format context
is "bitexact", which OpenCV's writer does not expose (its OPENCV_FFMPEG_WRITER_OPTIONS reach
the codec only). So after writing we replace those UIDs with ones derived from the file's own
content and recompute the CRC-32 elements of the masters that hold them.
"""
from __future__ import annotations

import hashlib
import os
import zlib
from pathlib import Path

_SEGMENT = 0x18538067
# Level-1 masters whose children we walk; their UIDs are the file's only random bytes.
_WALK = {0x1549A966, 0x1654AE6B, 0x1254C367, 0xAE, 0x7373, 0x63C0}
_UIDS = {0x73A4, 0x73C5, 0x63C5}  # SegmentUID, TrackUID, TagTrackUID
_CRC = 0xBF


def _vint(buf: bytes, pos: int, keep_marker: bool) -> tuple[int, int]:
    first = buf[pos]
    length = 1
    mask = 0x80
    while length <= 8 and not first & mask:
        mask >>= 1
        length += 1
    if length > 8:
        raise ValueError("bad EBML variable-length integer")
    value = first if keep_marker else first & (mask - 1)
    for b in buf[pos + 1:pos + length]:
        value = (value << 8) | b
    return value, pos + length


def _children(buf: bytearray, start: int, end: int):
    pos = start
    while pos < end:
        eid, p = _vint(buf, pos, True)
        size, data = _vint(buf, p, False)
        yield eid, pos, data, min(data + size, end)
        pos = data + size


def _fix(buf: bytearray, start: int, end: int, uid: bytes) -> None:
    """Rewrite UIDs below [start, end) and refresh a leading CRC-32 element."""
    crc_at = None
    for eid, _, data, stop in _children(buf, start, end):
        if eid == _CRC and crc_at is None:
            crc_at = (data, stop)
        elif eid in _UIDS:
            n = stop - data
            buf[data:stop] = (uid * (n // len(uid) + 1))[:n]
        elif eid in _WALK:
            _fix(buf, data, stop, uid)
    if crc_at is not None:
        d, s = crc_at
        buf[d:s] = zlib.crc32(bytes(buf[s:end])).to_bytes(4, "little")


def make_reproducible(path: str | Path) -> None:
    """Replace the random UIDs of the .mkv at ``path`` by content-derived ones, in place.

    Streams through the file (clusters are hashed in chunks, never held in memory), so a
    long recording costs one read and a few small writes.
    """
    path = Path(path)
    digest = hashlib.sha256()
    masters: list[tuple[int, int, bytearray]] = []  # (offset, data offset in buf, buf)
    with open(path, "r+b") as f:
        size = os.fstat(f.fileno()).st_size

        def head(pos):
            f.seek(pos)
            buf = f.read(16)
            eid, p = _vint(buf, 0, True)
            length, d = _vint(buf, p, False)
            return eid, d, length

        def hash_range(start, stop):
            f.seek(start)
            left = stop - start
            while left > 0:
                chunk = f.read(min(left, 1 << 20))
                if not chunk:
                    break
                digest.update(chunk)
                left -= len(chunk)

        pos = 0
        while pos < size:
            eid, d, length = head(pos)
            stop = min(pos + d + length, size)
            if eid != _SEGMENT:
                hash_range(pos, stop)
                pos = stop
                continue
            hash_range(pos, pos + d)
            child = pos + d
            while child < stop:
                cid, cd, clen = head(child)
                cstop = min(child + cd + clen, stop)
                if cid in _WALK:  # Info, Tracks, Tags: small; they hold the UIDs
                    f.seek(child)
                    masters.append((child, cd, bytearray(f.read(cstop - child))))
                else:
                    hash_range(child, cstop)
                child = cstop
            pos = stop
        # zero the UIDs first so the digest depends on the frames only, then write it
        for _, d, buf in masters:
            _fix(buf, d, len(buf), b"\0")
            digest.update(bytes(buf))
        uid = digest.digest()[:16]
        uid = bytes([uid[0] | 1]) + uid[1:]  # a UID must not be zero
        for offset, d, buf in masters:
            _fix(buf, d, len(buf), uid)
            f.seek(offset)
            f.write(bytes(buf))
