"""The core half of ``make demo``: the demo clip selection, the data-free (synthetic) run and the report it
writes on real clips."""

from motion_tensor import load_model
from motion_tensor.__main__ import DEMO_STYLES, demo_clip_paths, main
from motion_tensor.report import REPORT_TENSORS, paper


def test_demo_clips_form_the_style_actor_repetition_grid(mocap_dir):
    paths = demo_clip_paths(mocap_dir)
    cells = {(p.name.split("_")[1], p.parent.name) for p in paths}
    assert len(paths) == 30 and len(cells) == 10  # 5 actors x 2 styles, 3 takes each
    assert {style for _, style in cells} == set(DEMO_STYLES)
    assert {actor for actor, _ in cells} == {"bd", "bk", "dg", "mm", "tr"}


def test_demo_without_data_says_where_to_get_it_and_runs_on_synthetic_clips(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["demo", "--data", str(tmp_path / "no-clips"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "resources.mpi-inf.mpg.de/HDM05" in printed and "mocap.cs.cmu.edu" in printed
    assert "SYNTHETIC" in printed
    report = (out / "report.md").read_text(encoding="utf-8")
    assert report.startswith("# MotionTensor demo (synthetic data)")
    assert "| 6 | 8 |" in report
    model = load_model(out / "demo_model.npz")
    assert model.tensor.labels["style"] == ["deposit", "grab"] and len(model.tensor.labels["actor"]) == 5
    assert all(name.startswith("SYN_") for name in model.tensor.names.ravel())


def _paper_values():
    """(memory %, E_total, rating) of every row of the paper's Tables 1-3, as printed."""
    import csv
    from pathlib import Path
    with open(Path(paper.__file__).parent / "paper_tables.tsv", encoding="utf-8", newline="") as file:
        rows = csv.DictReader((line for line in file if not line.startswith("#")), delimiter="\t")
        return {(r["memory_percent"], r["e_total_deg"], r["visual_rating"]): f"Table {r['table']} {r['class']}"
                for r in rows}


def test_the_demo_report_sets_the_papers_tables_beside_ours(mocap_dir, tmp_path):
    """The report ``demo`` writes, on three actors' takes of the report's classes (the full set takes
    longer, not differently): the paper's rows as printed beside ours, its tensors named right."""
    data = tmp_path / "data" / "hdm05" / "cut_amc"
    source = mocap_dir / "hdm05" / "cut_amc"
    actors = ("bk", "dg", "mm")
    (data / "asf").mkdir(parents=True)
    for actor in actors:
        (data / "asf" / f"HDM_{actor}.asf").symlink_to(source / "asf" / f"HDM_{actor}.asf")
    for name in {name for spec in REPORT_TENSORS for name in spec.classes}:
        (data / name).mkdir()
        for actor in actors:
            for path in sorted((source / name).glob(f"HDM_{actor}_{name}_*.amc"))[:3]:
                (data / name / path.name).symlink_to(path)
    out = tmp_path / "out"
    assert main(["demo", "--data", str(tmp_path / "data"), "--out", str(out)]) == 0
    text = (out / "report.md").read_text(encoding="utf-8")
    values = _paper_values()
    cited = 0
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if not line.startswith("|") or len(cells) < 14 or not cells[-5].startswith("Table "):
            continue
        setting, memory, formula, error, rating = cells[-5:]
        assert (memory, error, rating) in values, line          # the paper's figures, as printed
        assert setting.startswith(values[memory, error, rating] + ":")
        float(error), float(formula)
        cited += 1
    assert cited >= 20
    assert "71 x 119 x 5 x 3 x 3" in text and "60 x 119 x 5 x 4 x 3" in text
    assert "Tables 2 and 3" not in text and "is a typo" not in text
    lowered = text.lower()
    assert not any(phrase in lowered for phrase in ("not available", "unavailable", "n/a", "opening pages"))
