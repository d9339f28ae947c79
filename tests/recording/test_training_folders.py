"""train-gestures over several clip folders, evaluate-gestures --by a meta field."""
import synth

from handcoach.cli import main
from handcoach.datasets import list_clips
from handcoach.gestures.evaluate import by_groups


def _folders(tmp_path):
    a, b = tmp_path / "recorded", tmp_path / "synthetic"
    synth.write_clip(a / "alice-01.mkv", ("positive", "negative"), seed=1, n_hold=12,
                     meta={"subject": "alice", "camera": {"kind": "device"}})
    synth.write_clip(a / "bob-01.mkv", ("reward", "neutral"), seed=2, n_hold=12,
                     meta={"subject": "bob", "camera": {"kind": "file"}})
    synth.write_clip(b / "s-00.mkv", ("positive", "punishment"), seed=3, n_hold=12)
    synth.write_clip(b / "s-01.mkv", (), seed=4)
    return a, b


def test_train_gestures_takes_several_folders_and_counts_each_ones_windows(tmp_path, capsys):
    a, b = _folders(tmp_path)
    model = tmp_path / "m.model"
    assert main(["train-gestures", str(a), str(b), "-o", str(model), "--folds", "2",
                 "--quiet"]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if "training windows" in line and ": " in line
             and line.startswith(str(tmp_path))]
    assert [line.split(":")[0] for line in lines] == [str(a), str(b)]
    counts = [int(line.split(", ")[1].split()[0]) for line in lines]
    assert all(n > 0 for n in counts)
    total = [line for line in out.splitlines() if line.startswith("training windows:")][0]
    assert int(total.split()[2]) == sum(counts)  # "training windows: N from 4 clips ..."

    assert main(["evaluate-gestures", str(model), str(a), "--report", str(tmp_path / "r"),
                 "--by", "meta.subject", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "meta.subject=alice: 1 clips, 2 segments" in out
    assert "meta.subject=bob: 1 clips, 2 segments" in out
    assert "| meta.subject | alice |" in (tmp_path / "r" / "report.md").read_text()
    assert main(["evaluate-gestures", str(model), str(a), "--report", str(tmp_path / "r2"),
                 "--by", "meta.subjct", "--quiet"]) == 2
    assert "no clip has this meta field; fields present: meta.camera, meta.subject" in \
        capsys.readouterr().err


def test_by_groups_reads_nested_meta_and_groups_missing_values(tmp_path):
    a, b = _folders(tmp_path)
    clips = list_clips(a) + list_clips(b)
    assert by_groups(clips, "meta.camera.kind") == {"device": [0], "file": [1], "(none)": [2, 3]}
    assert by_groups(clips, "subject") == {"alice": [0], "bob": [1], "(none)": [2, 3]}
