"""The dance's table (mirrorlab.results.dance_table): its rows, their commands and their Markdown."""
import shlex

from mirrorlab.__main__ import build_parser
from mirrorlab.results.dance_table import CLIPS, DANCE_ROWS, dance_lines


def test_every_tracker_runs_both_dances_from_true_targets_and_where_a_reader_reads_its_features_from_pictures():
    for checkpoint in {r.checkpoint for r in DANCE_ROWS}:
        rows = [r for r in DANCE_ROWS if r.checkpoint == checkpoint]
        sources = ("ground-truth",) if "dance-tracking" in checkpoint else ("ground-truth", "understand")
        assert {(r.clip, r.targets) for r in rows} == {(c, t) for c in CLIPS for t in sources}
    # the thesis's torso at a quarter speed, the dance's torso at 1x and 0.5x, on the whole-clip path
    assert {(r.checkpoint.split("/")[0], r.speed, r.path) for r in DANCE_ROWS if r.agent == "humanoid"} == {
        ("humanoid-dance-tracking", 1.0, "whole-clip"), ("humanoid-dance-tracking", 0.5, "whole-clip"),
        ("humanoid-thesis-dance-tracking", 0.25, "whole-clip"), ("humanoid-tracking", 0.25, "whole-clip")}


def test_each_rows_command_is_one_the_dance_command_takes():
    parser = build_parser()
    for row in DANCE_ROWS:
        words = shlex.split(row.command())
        assert words[:3] == ["python", "-m", "mirrorlab"]
        a = parser.parse_args(words[3:])
        assert (a.clip, a.speed, a.lead, a.targets) == (row.clip, row.speed, row.lead, row.targets)
        assert a.path == (row.path if row.agent == "humanoid" else "frame-by-frame")


def test_the_tables_lines_name_the_controller_and_the_ratio_to_one_frame_behind():
    row = {"title": "the dance's torso (64 N m), the dance's tracker", "checkpoint": "humanoid-dance-tracking/last.pt",
           "clip": "dance_b", "speed": 1.0, "targets": "ground-truth", "wrist_error_mm": 22.5, "lag_frames": 0,
           "one_frame_behind": {"wrist_error_mm": 21.8}, "controller_wrist_mm": 5.7, "path_vs_human_mm": 59.1,
           "nearest_vs_human_mm": 59.0}
    line = [x for x in dance_lines([row]) if x.startswith("| the dance's torso")]
    assert len(line) == 1 and "kickstarted by the torso's computed-torque controller" in line[0]
    assert "| 22.5 | 21.8 | 1.03 | 0 | 5.7 | 59.1 | 59.0 |" in line[0]
