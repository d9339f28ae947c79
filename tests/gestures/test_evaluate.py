import csv
import json
from types import SimpleNamespace as S

import pytest

from handcoach.datasets import list_clips
from handcoach.gestures import evaluate, match_segments
from handcoach.gestures.evaluate import false_alarm_kind, miss_kind, summarise


def seg(start, end, gesture):
    return S(start=start, end=end, gesture=gesture)


FPS = 10.0  # frame i at i / 10 s


def test_the_first_emission_of_the_gesture_inside_the_segment_detects_it():
    lat, fa = match_segments([seg(10, 20, "reward")], [(1.25, "reward")], FPS)
    assert lat == [pytest.approx(0.25)] and fa == []


def test_an_emission_up_to_0_2_s_before_the_start_counts_with_negative_latency():
    assert match_segments([seg(10, 20, "reward")], [(0.8, "reward")], FPS)[0] == [pytest.approx(-0.2)]
    lat, fa = match_segments([seg(10, 20, "reward")], [(0.79, "reward")], FPS)
    assert lat == [None] and fa == [0]


def test_an_emission_up_to_0_3_s_after_the_end_counts():
    assert match_segments([seg(10, 20, "reward")], [(2.3, "reward")], FPS)[0] == [pytest.approx(1.3)]
    assert match_segments([seg(10, 20, "reward")], [(2.31, "reward")], FPS)[0] == [None]


def test_another_gesture_first_inside_the_segment_misses_it():
    lat, fa = match_segments([seg(10, 20, "reward")], [(1.1, "punishment"), (1.3, "reward")], FPS)
    assert lat == [None]
    assert fa == [0]  # the punishment; the late reward is inside a reward window: no false alarm


def test_another_gesture_in_the_margin_before_the_start_does_not_count():
    lat, fa = match_segments([seg(10, 20, "reward")], [(0.9, "punishment"), (1.3, "reward")], FPS)
    assert lat == [pytest.approx(0.3)] and fa == [0]


def test_repeats_inside_the_window_are_not_false_alarms():
    lat, fa = match_segments([seg(10, 20, "neutral")], [(1.1, "neutral"), (1.5, "neutral"), (1.9, "neutral")], FPS)
    assert lat == [pytest.approx(0.1)] and fa == []


def test_one_emission_serves_one_segment():
    segs = [seg(10, 20, "positive"), seg(21, 30, "positive")]
    lat, fa = match_segments(segs, [(2.05, "positive")], FPS)  # in both windows
    assert lat == [pytest.approx(1.05), None] and fa == []


def test_events_with_no_segment_are_false_alarms():
    lat, fa = match_segments([], [(0.5, "negative"), (3.0, "reward")], FPS)
    assert lat == [] and fa == [0, 1]


def test_each_false_alarm_is_told_by_where_it_falls():
    segs = [seg(10, 20, "reward"), seg(35, 45, "neutral")]
    kind = lambda t, g: false_alarm_kind(t, g, segs, FPS)  # noqa: E731
    assert kind(1.5, "positive") == "confusion"   # while the reward is held
    assert kind(0.5, "reward") == "early"         # before the reward's -0.2 s margin
    assert kind(2.3, "positive") == "between"     # in the gap, no segment of its own near
    assert kind(2.8, "reward") == "late"          # after the reward's +0.3 s margin, within 1 s
    assert kind(3.5, "reward") == "confusion"     # while the neutral is held
    assert kind(5.1, "reward") == "between"       # more than 1 s after the reward
    assert false_alarm_kind(1.0, "reward", [], FPS) == "no_hand"


def test_summarise_counts_the_false_alarms_by_kind():
    clips = [S(annotation=S(segments=[seg(10, 20, "reward")]), fps=FPS, n_frames=60),
             S(annotation=None, fps=FPS, n_frames=60)]
    ev = lambda t, g: (0, S(t=t, gesture=g))  # noqa: E731
    runs = [{"events": [ev(0.5, "reward"), ev(1.2, "reward"), ev(1.5, "negative"), ev(4.0, "positive")]},
            {"events": [ev(2.0, "neutral")]}]
    r = summarise(clips, runs)
    assert r["false_alarms"] == 4
    assert r["false_alarm_kinds"] == {"confusion": 1, "early": 1, "late": 0, "between": 1, "no_hand": 1}
    assert sum(r["false_alarm_kinds"].values()) == r["false_alarms"]


def _rows(frames, cand=0.8, state=0.8, box=0.7, label="reward"):
    return [(i, cand, state, box, label) for i in frames]


def test_each_miss_is_told_by_the_first_stage_that_lost_the_hand():
    s = seg(10, 20, "reward")
    assert miss_kind(s, _rows(range(10, 20), cand=0.1), k=4) == "roi"
    assert miss_kind(s, _rows(range(10, 20), cand=0.1, state=0.0, box=0.0), k=4) == "roi"  # the first stage
    assert miss_kind(s, _rows(range(10, 20), state=0.2), k=4) == "tracking"
    assert miss_kind(s, _rows(range(10, 20), box=0.2, label=None), k=4) == "box"
    assert miss_kind(s, _rows(range(10, 20), label="none"), k=4) == "classifier"
    assert miss_kind(s, _rows(range(10, 20), label="positive"), k=4) == "classifier"
    assert miss_kind(s, _rows(range(10, 20)), k=4) == "decoder"  # read for 10 frames, yet missed
    # half the frames found is enough; fewer is not
    half = _rows(range(10, 15)) + _rows(range(15, 20), cand=0.0)
    assert miss_kind(s, half, k=4) == "decoder"
    assert miss_kind(s, _rows(range(10, 14)) + _rows(range(14, 20), cand=0.0), k=4) == "roi"
    # k frames in a row: a frame read otherwise, or a frame without a box, breaks the run
    broken = _rows(range(10, 13)) + _rows([13], label="none") + _rows(range(14, 17))
    assert miss_kind(s, broken, k=4) == "classifier"
    assert miss_kind(s, _rows([10, 11, 12, 14, 15, 16]), k=4) == "classifier"
    # only the segment's own frames count; none of them boxed: nothing to tell
    assert miss_kind(s, _rows(range(0, 10)) + _rows(range(20, 30)), k=4) == "unboxed"


def test_summarise_counts_the_misses_by_kind_and_replayed_events_by_none():
    clips = [S(annotation=S(segments=[seg(10, 20, "reward"), seg(30, 40, "neutral"), seg(45, 55, "neutral")]),
               fps=FPS, n_frames=60)]
    ev = lambda t, g: (0, S(t=t, gesture=g))  # noqa: E731
    stages = _rows(range(10, 20), label="none") + _rows(range(30, 40), cand=0.0) + _rows(range(45, 55), label="neutral")
    run = {"events": [ev(4.6, "neutral")], "stages": stages, "k": 4}
    r = summarise(clips, [run])
    assert r["miss_kinds"] == {"roi": 1, "tracking": 0, "box": 0, "classifier": 1, "decoder": 0, "unboxed": 0}
    replay = summarise(clips, [{"events": run["events"]}])  # an operating point's replay: no stages
    assert sum(replay["miss_kinds"].values()) == 0


def test_the_misses_of_a_run_add_up_and_are_told_by_the_boxes(synth_clips, synth_model, tmp_path):
    import copy

    strict = copy.deepcopy(synth_model)
    strict.classifier.threshold = 1e6  # nothing is ever read as a gesture: every segment missed
    report = evaluate(strict, list_clips(synth_clips), tmp_path / "r", progress=False, log=lambda *a: None)
    kinds = report["miss_kinds"]
    assert sum(kinds.values()) == report["segments"] == 20
    assert kinds["classifier"] >= 15  # the drawn hands are found and tracked, then read as none
    md = (tmp_path / "r" / "report.md").read_text()
    assert "missed 20 (where they were lost:" in md
    assert "| missed: roi / tracking / box / classifier / decoder / unboxed |" in md  # per condition too
    assert all(sum(v["miss_kinds"].values()) == v["segments"] for v in report["conditions"]["skin"].values())
    rows = list(csv.DictReader(open(tmp_path / "r" / "misses.csv")))
    assert len(rows) == 20 and {r["kind"] for r in rows} <= set(kinds)
    assert sum(r["kind"] == "classifier" for r in rows) == kinds["classifier"]
    # read nowhere as a gesture, at the annotated boxes neither; the boxes read were on the hand
    assert {r["at_annotated"] for r in rows} == {"missed"}
    assert all(0.3 <= float(r["box_iou"]) <= 1 for r in rows if r["kind"] == "classifier")

    def far(boxes, size):  # annotated boxes in the corner away from the hand: no stage is near them
        w, h = size
        return [[f, 0 if x + bw / 2 > w / 2 else w - bw, 0 if y + bh / 2 > h / 2 else h - bh, bw, bh]
                for f, x, y, bw, bh in boxes]

    clips = list_clips(_with_boxes(synth_clips, tmp_path / "far", far))
    report = evaluate(strict, clips, tmp_path / "r2", progress=False, log=lambda *a: None)
    assert report["miss_kinds"]["roi"] == 20
    assert all(float(r["box_iou"]) < 0.3 for r in csv.DictReader(open(tmp_path / "r2" / "misses.csv")))

    own = evaluate(synth_model, list_clips(synth_clips), tmp_path / "r3", progress=False, log=lambda *a: None)
    missed = round(sum((1 - r) * own["segments_per_gesture"][g] for g, r in own["detection_rate"].items()
                       if r is not None))
    assert sum(own["miss_kinds"].values()) == missed


def test_evaluate_writes_every_report_file_with_the_metrics(synth_clips, synth_model, tmp_path):
    clips = list_clips(synth_clips)
    report = evaluate(synth_model, clips, tmp_path / "r", progress=False, log=lambda *a: None)
    out = tmp_path / "r"
    assert {p.name for p in out.iterdir()} == {"events.csv", "misses.csv", "report.json", "report.md",
                                               "confusion.png", "operating.png"}
    stored = json.loads((out / "report.json").read_text())
    assert stored["segments"] == 20 and stored["clips"] == 5
    assert stored["mean_detection_rate"] == report["mean_detection_rate"]
    assert len(stored["confusion"]) == 6
    rows = list(csv.reader(open(out / "events.csv")))
    assert rows[0] == ["clip", "frame", "t", "gesture", "score"]
    assert len(rows) - 1 >= 1
    assert "skin" in stored["conditions"]
    assert stored["roi_iou_mean"] > 0.5 and stored["fps"] > 0
    assert "mean detection rate" in (out / "report.md").read_text()
    assert sum(stored["false_alarm_kinds"].values()) == stored["false_alarms"]
    # the decoder settings the run used, so that a report says what it measured
    assert stored["model"]["decoder"] == synth_model.config.decoder and stored["model"]["other_track_k"] is None
    assert f"- decoder: 'none' threshold {float(synth_model.classifier.threshold):g}, holds after k = 4 frames, " \
           "released after 3 (frame counts at 30 frames/s)" in (out / "report.md").read_text()


def test_a_report_names_other_track_k_and_smoothing_when_the_model_has_them(synth_clips, synth_model, tmp_path):
    import dataclasses

    model = dataclasses.replace(synth_model, config=dataclasses.replace(synth_model.config, other_track_k=6,
                                                                        smooth=0.5))
    evaluate(model, list_clips(synth_clips)[:1], tmp_path / "r", progress=False, log=lambda *a: None)
    text = (tmp_path / "r" / "report.md").read_text()
    assert "scores smoothed by 0.5, other tracks after 6 frames while the last event's is tracked" in text
    assert json.loads((tmp_path / "r" / "report.json").read_text())["model"]["other_track_k"] == 6


def test_the_operating_point_at_the_models_threshold_is_the_run_itself(synth_clips, synth_model, tmp_path):
    report = evaluate(synth_model, list_clips(synth_clips), tmp_path / "r", progress=False, log=lambda *a: None)
    points = report["operating_points"]
    own = [p for p in points if p["model"]]
    assert len(own) == 1 and own[0]["threshold"] == pytest.approx(float(synth_model.classifier.threshold))
    assert own[0]["mean_detection_rate"] == report["mean_detection_rate"]
    assert own[0]["false_alarms_per_minute"] == report["false_alarms_per_minute"]
    assert [p["threshold"] for p in points] == sorted(p["threshold"] for p in points)
    assert "Operating points" in (tmp_path / "r" / "report.md").read_text()


def test_the_hold_points_at_another_k_are_what_a_run_with_that_k_gives(synth_clips, synth_model, tmp_path):
    import dataclasses

    from handcoach.gestures.evaluate import HOLD_FRAMES

    quiet = dict(progress=False, log=lambda *a: None)
    clips = list_clips(synth_clips)
    report = evaluate(synth_model, clips, tmp_path / "r", **quiet)
    own_k = synth_model.config.decoder["k"]
    assert {p["k"] for p in report["hold_points"]} == set(HOLD_FRAMES) - {own_k}
    assert not any(p["model"] for p in report["hold_points"])
    k8 = dataclasses.replace(synth_model, config=dataclasses.replace(
        synth_model.config, decoder={**synth_model.config.decoder, "k": 8}))
    run8 = evaluate(k8, clips, tmp_path / "r8", **quiet)
    thr = float(synth_model.classifier.threshold)
    replayed = [p for p in report["hold_points"] if p["k"] == 8 and p["threshold"] == thr][0]
    for key in ("mean_detection_rate", "false_alarms_per_minute", "latency_median_s"):
        assert replayed[key] == run8[key]
    assert run8["latency_median_s"] > report["latency_median_s"]  # k matters: holds start later
    back = [p for p in run8["hold_points"] if p["k"] == own_k and p["threshold"] == thr][0]
    assert back["mean_detection_rate"] == report["mean_detection_rate"]
    md = (tmp_path / "r" / "report.md").read_text()
    assert "at other hold lengths" in md
    # each hold length's median latency at the model's threshold, as the replay measured it
    line = next(ln for ln in md.splitlines() if ln.startswith("Median latency at the model's threshold"))
    at = {p["k"]: p for p in report["hold_points"] if p["threshold"] == thr}
    for k in HOLD_FRAMES:
        lat = report["latency_median_s"] if k == own_k else at[k]["latency_median_s"]
        assert f"k = {k}: {lat:.2f} s" in line


def test_a_threshold_above_every_score_holds_nothing(synth_clips, synth_model):
    from handcoach.gestures import GestureRecognizer
    from handcoach.gestures.evaluate import _clip_run, operating_points

    clips = list_clips(synth_clips)
    rec = GestureRecognizer(synth_model)
    runs = [_clip_run(rec, c) for c in clips]
    assert any(r["events"] for r in runs)  # the model's own threshold does hold gestures
    top = max(s for r in runs for tracks in r["tracks"] for _, _, s in tracks)
    point = [p for p in operating_points(synth_model, clips, runs, thresholds=(top + 1.0,)) if not p["model"]][0]
    assert point["mean_detection_rate"] == 0.0 and point["false_alarms_per_minute"] == 0.0


def test_operating_points_replay_a_steady_decoder_too(synth_clips, synth_model, tmp_path):
    import dataclasses

    from handcoach.gestures.pipeline import STEADY_DECODER

    steady = dataclasses.replace(synth_model, config=dataclasses.replace(
        synth_model.config, decoder=dict(STEADY_DECODER)))
    report = evaluate(steady, list_clips(synth_clips), tmp_path / "r", progress=False, log=lambda *a: None)
    own = [p for p in report["operating_points"] if p["model"]][0]
    assert own["mean_detection_rate"] == report["mean_detection_rate"]
    assert own["false_alarms_per_minute"] == report["false_alarms_per_minute"]


def test_a_frame_of_the_wrong_size_names_the_clip_and_writes_nothing(synth_model, tmp_path):
    import numpy as np

    class Bad:
        path = tmp_path / "bad.mkv"
        name = "bad"
        annotation = None
        n_frames = 3
        fps = 30.0

        def frames(self):
            yield 0, 0.0, np.zeros((120, 160, 3), np.uint8)
            yield 1, 1 / 30, np.zeros((100, 160, 3), np.uint8)

    with pytest.raises(ValueError, match="bad.mkv.*160x100"):
        evaluate(synth_model, [Bad()], tmp_path / "r", progress=False, log=lambda *a: None)
    assert not (tmp_path / "r").exists()


def _with_boxes(src, dst, change):
    """A copy of the clip folder ``src`` in ``dst`` whose annotations' boxes are ``change(boxes,
    frame_size)``."""
    import shutil

    dst.mkdir()
    for p in src.iterdir():
        if p.suffix == ".json":
            data = json.loads(p.read_text())
            data["boxes"] = change(data.get("boxes", []), data["frame_size"])
            (dst / p.name).write_text(json.dumps(data))
        elif p.is_file():
            shutil.copy(p, dst / p.name)
    return dst


def test_at_the_annotated_boxes_each_box_is_read_and_decoded_beside_the_pipeline(synth_clips, synth_model, tmp_path):
    clips = list_clips(synth_clips)
    report = evaluate(synth_model, clips, tmp_path / "r", progress=False, log=lambda *a: None)
    b = report["annotated_boxes"]
    assert b["clips"] == 4 and b["segments"] == 20  # the clip without a hand has no boxes
    assert 0 < b["boxed_frames"] <= sum(len(c.annotation.boxes) for c in clips)
    # every segment is in a boxed clip: the pipeline's side is the report's own
    assert b["pipeline"]["mean_detection_rate"] == report["mean_detection_rate"]
    assert b["annotated"]["mean_detection_rate"] > 0.5  # the drawn hands, at their own boxes
    assert "At the annotated boxes" in (tmp_path / "r" / "report.md").read_text()


def test_annotated_boxes_away_from_the_hand_detect_nothing_and_leave_the_pipeline_alone(
        synth_clips, synth_model, tmp_path):
    def far(boxes, size):  # the same box in the frame's corner farthest from the hand
        w, h = size
        return [[f, 0 if x + bw / 2 > w / 2 else w - bw, 0 if y + bh / 2 > h / 2 else h - bh, bw, bh]
                for f, x, y, bw, bh in boxes]

    clips = list_clips(_with_boxes(synth_clips, tmp_path / "far", far))
    report = evaluate(synth_model, clips, tmp_path / "r", progress=False, log=lambda *a: None)
    here = evaluate(synth_model, list_clips(synth_clips), tmp_path / "r0", progress=False, log=lambda *a: None)
    assert report["annotated_boxes"]["annotated"]["mean_detection_rate"] == 0.0
    assert report["mean_detection_rate"] == here["mean_detection_rate"] > 0.5


def test_without_annotated_boxes_there_are_no_figures_at_them(synth_clips, synth_model, tmp_path):
    clips = list_clips(_with_boxes(synth_clips, tmp_path / "nobox", lambda boxes, size: []))
    report = evaluate(synth_model, clips, tmp_path / "r", progress=False, log=lambda *a: None)
    assert report["annotated_boxes"] is None
    assert "At the annotated boxes" not in (tmp_path / "r" / "report.md").read_text()
    assert report["mean_detection_rate"] is not None
