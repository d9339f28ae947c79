"""Reproducible Matroska: content-derived UIDs and CRC-32 elements that still check out."""
import zlib

import numpy as np

from handcoach.datasets import Annotation, write_clip
from handcoach.datasets import mkv


def _masters(buf):
    for eid, _, data, stop in mkv._children(buf, 0, len(buf)):
        if eid == mkv._SEGMENT:
            for cid, _, cdata, cstop in mkv._children(buf, data, stop):
                yield cid, cdata, cstop


def test_rewritten_header_keeps_valid_crcs_and_nonzero_uids(tmp_path):
    frames = [np.full((24, 32, 3), 40 * i, np.uint8) for i in range(4)]
    write_clip(tmp_path / "a.mkv", frames, Annotation(1, 10.0, (32, 24)))
    buf = bytearray((tmp_path / "a.mkv").read_bytes())
    checked = 0
    uids = []
    for cid, data, stop in _masters(buf):
        if cid not in mkv._WALK:
            continue
        kids = list(mkv._children(buf, data, stop))
        if kids and kids[0][0] == mkv._CRC:
            _, _, cd, cs = kids[0]
            assert bytes(buf[cd:cs]) == zlib.crc32(bytes(buf[cs:stop])).to_bytes(4, "little")
            checked += 1
        if cid == 0x1549A966:  # Info holds the SegmentUID
            uids += [bytes(buf[d:s]) for e, _, d, s in kids if e == 0x73A4]
    assert checked >= 2
    assert uids and all(any(u) for u in uids)
