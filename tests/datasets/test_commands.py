"""`handcoach render-clips` and `handcoach check-clips` from the command line."""
import json
import shutil

from handcoach.cli import main


def test_check_clips_summarises_a_valid_folder(synthetic_clips_dir, capsys):
    assert main(["check-clips", str(synthetic_clips_dir)]) == 0
    out = capsys.readouterr().out
    assert "6 clips" in out and "all valid" in out and "320x240 (6)" in out
    for g in ("positive", "negative", "reward", "punishment", "neutral"):
        assert f"    {g:<11}    2" in out
    assert "clips without segments: 1" in out


def test_check_clips_lists_every_problem_and_exits_non_zero(synthetic_clips_dir, tmp_path,
                                                           capsys):
    folder = tmp_path / "clips"
    shutil.copytree(synthetic_clips_dir, folder)
    ann = json.loads((folder / "clip-001.json").read_text())
    ann["segments"][0]["gesture"] = "wave"
    (folder / "clip-001.json").write_text(json.dumps(ann))
    (folder / "clip-002.json").unlink()
    assert main(["check-clips", str(folder)]) == 1
    err = capsys.readouterr().err
    assert "clip-001.json: segments[0].gesture: unknown gesture 'wave'" in err
    assert "clip-002.mkv: clip without an annotation" in err
    assert "2 problem(s)" in err


def test_check_clips_on_a_missing_folder_is_a_one_line_error(tmp_path, capsys):
    assert main(["check-clips", str(tmp_path / "nope")]) == 2
    assert "clip folder not found" in capsys.readouterr().err


def test_render_clips_writes_clips_that_check_clips_accepts(tmp_path, capsys):
    out = tmp_path / "clips"
    assert main(["render-clips", str(out), "--clips", "1", "--seed", "3", "--no-hand", "1",
                 "--size", "64x48"]) == 0
    assert "wrote 1 clips" in capsys.readouterr().out
    assert main(["check-clips", str(out)]) == 0


def test_render_clips_refuses_more_empty_clips_than_clips(tmp_path, capsys):
    assert main(["render-clips", str(tmp_path), "--clips", "2", "--no-hand", "3"]) == 2
    assert "'no_hand' parameter must be an integer in 0..2" in capsys.readouterr().err
