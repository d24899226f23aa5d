"""The report command: Markdown tables and PNG plots for a small real tensor."""

import re
from pathlib import Path

import numpy as np
import pytest

from motion_tensor.__main__ import main
from motion_tensor.ratings import RatingRow, write_ratings_csv
from motion_tensor.report import TensorSpec, class_clips, paper, write_report
from motion_tensor.tensor import MotionModel, build_tensor
from motion_tensor.tensor.metrics import _dof_matrix, memory_percent, pca_baseline, pca_memory_percent
from tolerances import projection_tolerance

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def report(mocap_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    ratings = out / "ratings_in.csv"
    write_ratings_csv(ratings, [RatingRow("ann", "hop", {"dof": dof}, 1.0, e_mot, "A", grade, 9.0)
                                for dof, e_mot, grade in ((60, 0.5, "EXCELLENT"), (30, 2.0, "VERY_GOOD"),
                                                          (10, 6.0, "GOOD"), (3, 12.0, "POOR"))])
    spec = TensorSpec("hop", "(iii) hopBothLegs1hops: actor x repetition", ("hopBothLegs1hops",),
                      n_actors=3, paper_class="walk")
    path = write_report(mocap_dir, out, progress=lambda _: None, tensors=[spec],
                        fig5_classes=("hopBothLegs1hops",), pca_tensor="hop", ratings=[ratings])
    return path, path.read_text(encoding="utf-8")


def _rows(text, heading):
    """Table rows (lists of cells) of the first table after ``heading``."""
    block = text.split(heading, 1)[1].split("\n\n")[1:3]
    table = next(b for b in block if b.startswith("|"))
    return [[c.strip() for c in line.strip("|").split("|")] for line in table.splitlines()[2:]]


def test_report_writes_markdown_tables_and_png_plots(report):
    path, text = report
    for heading in ("## Our tensors and the paper's", "## Ours ÷ the paper's", "### Data layout",
                    "### Frame x DOF layout (", "### Frame x DOF layout: natural modes",
                    "### PCA comparison (Fig. 6)", "### Representations",
                    "### Fig. 6 as the paper ran it", "## Fig. 5", "## Table 4"):
        assert heading in text
    for name in re.findall(r"!\[[^]]*\]\(([^)]+)\)", text):
        assert (path.parent / name).read_bytes()[:8] == PNG_SIGNATURE
    assert len(re.findall(r"!\[", text)) == 3


def test_report_links_the_ratings_analysis(report):
    path, text = report
    section = text.split("## Visual ratings", 1)[1]
    assert "4 ratings (4 graded" in section and "rho of grade against E_mot 1.000" in section
    assert "above E_mot 6.000°" in section  # grade 3 ("small differences") is first reached there
    assert "[ratings.md](ratings.md)" in section and (path.parent / "ratings.md").is_file()
    # below "good" (grade 4 or worse) from 12°: ours beside the paper's, from its ratings of its E_total
    assert "Rated below \"good\" (grade 4 or worse) from E_mot 12° here" in section
    assert "6.447° (Table 1 walk), 6.68° (Table 2 grab)" in section


def test_report_numbers_match_the_model(mocap_dir, report):
    _, text = report
    clips = class_clips(mocap_dir, ("hopBothLegs1hops",), n_actors=3)
    tensor = build_tensor(clips, group_size=None)   # the paper's raw cosine, as the report
    model = MotionModel(tensor)
    rows = {r[0]: r for r in _rows(text, "### Frame x DOF layout (")}
    frames = tensor.n_frames
    half = max(1, round(0.5 * frames))
    row = rows[f"frame {half}"]
    truncated = model.truncate({"frame": half})
    assert row[1] == " x ".join(str(r) for r in truncated.core.shape)
    assert float(row[4]) == pytest.approx(memory_percent(tensor.data.shape, truncated.core.shape), abs=1e-4)
    assert float(row[5]) == pytest.approx(truncated.e_total(), abs=1e-4)
    assert float(row[6]) >= 0 and float(row[8]) <= float(row[7]) + 1e-4  # HOOI residual <= HOSVD's
    assert rows["none (full rank)"][5] == "0.0000"
    fig5 = _rows(text, "## Fig. 5")
    motions = len(class_clips(mocap_dir, ("hopBothLegs1hops",)))     # every actor with 3 takes
    assert motions >= 12        # the paper's "lossless up to 12" needs 12 motions
    assert fig5[0][0] == "hopBothLegs1hops" and len(fig5[0]) == 1 + motions and fig5[0][-1] == "0.000"
    errors = [float(e) for e in fig5[0][1:]]
    assert errors == sorted(errors, reverse=True)
    # the largest difference over every k, each within its DOF subspace's conditioning (printed to
    # two digits: 5 % up)
    difference = float(re.search(r"reconstructions is ([0-9.e+-]+)", text).group(1))
    poses = _dof_matrix(tensor)
    singular = np.linalg.svd(poses, compute_uv=False)
    bound = max(projection_tolerance(poses, k, singular) for k in range(1, tensor.n_dofs + 1))
    assert difference <= 1.05 * bound
    # Fig. 6 table: each method's best within the budget, at the E_total the model gives
    pca_rows = _rows(text, "### PCA comparison (Fig. 6)")
    assert [int(r[0]) for r in pca_rows] == [2, 5, 10, 15, 20, 30, 40, 60, 80, 100]
    natural = tensor.data.shape[2:]
    for budget, multimode, uncentred, centred in pca_rows:
        if multimode != "-":
            f, d, e = re.fullmatch(r"frame (\d+), dof (\d+): ([0-9.]+)", multimode).groups()
            assert memory_percent(tensor.data.shape, (int(f), int(d), *natural)) <= int(budget)
            assert float(e) == pytest.approx(model.truncate({"frame": int(f), "dof": int(d)}).e_total(),
                                             abs=1e-3)
        for cell, centered in ((uncentred, False), (centred, True)):
            if cell != "-":
                k, e = re.fullmatch(r"k=(\d+): ([0-9.]+)", cell).groups()
                assert pca_memory_percent(tensor, int(k), centered) <= int(budget)
                assert float(e) == pytest.approx(pca_baseline(tensor, int(k), centered), abs=1e-3)
    assert pca_rows[-1][1] != "-" and pca_rows[-1][2] != "-"


def test_report_command_without_data_fails_cleanly(tmp_path, capsys):
    status = main(["report", "--data", str(tmp_path), "--out", str(tmp_path / "out")])
    assert status == 2
    assert "no HDM05 clips" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_report_compares_quaternion_and_euler_representations(report):
    _, text = report
    rows = _rows(text, "### Representations")
    assert [r[0] for r in rows] == ["quaternion"] * 4 + ["euler"] * 4
    assert rows[0][1] == "119 of 119" and rows[4][1] == "62 of 62"
    assert float(rows[0][3]) < 1e-3 and float(rows[4][4]) < 1e-3  # full rank: lossless in both
    assert float(rows[3][3]) > float(rows[0][3])


def test_report_runs_fig_6_in_euler_angles_at_equal_numbers_of_components(mocap_dir, report):
    _, text = report
    rows = _rows(text, "### Fig. 6 as the paper ran it")
    assert [int(r[0]) for r in rows] == [40, 30, 20, 10, 5]
    tensor = build_tensor(class_clips(mocap_dir, ("hopBothLegs1hops",), n_actors=3),
                          representation="euler", group_size=None)
    for k, centred, uncentred, both in rows:
        for cell, centered in ((centred, True), (uncentred, False)):
            memory, error = (float(x) for x in cell.split(", "))
            assert memory == pytest.approx(pca_memory_percent(tensor, int(k), centered), abs=5e-3)
            assert error == pytest.approx(pca_baseline(tensor, int(k), centered), abs=5e-5)
        frames, memory, error = both.split(", ")
        assert float(memory) < float(uncentred.split(", ")[0])   # halving frames saves memory


def test_the_full_reports_tensors_exist_in_the_data(manifest):
    """The issue's tensors (i)-(iv): 5 actors x 3 takes for grab/deposit, 3 x 3 for (iii), and at
    least 4 actors x 3 takes for every Fig. 5 class."""
    from collections import Counter

    from motion_tensor.report import FIG5_CLASSES, REPORT_TENSORS
    takes = Counter((row["class"], row["actor"]) for row in manifest
                    if row["path"].startswith("hdm05/cut_amc/") and row["path"].endswith(".amc"))

    def actors_with_three_takes(*classes):
        actors = {a for (_, a) in takes}
        return sorted(a for a in actors if all(takes[(c, a)] >= 3 for c in classes))

    assert actors_with_three_takes("grabHighR", "depositFloorR") == ["bd", "bk", "dg", "mm", "tr"]
    for spec in REPORT_TENSORS:
        assert len(actors_with_three_takes(*spec.classes)) >= 3, spec.key
    for name in FIG5_CLASSES:
        assert len(actors_with_three_takes(name)) >= 4, name     # at least 12 motions for Fig. 5


def _paper_columns(text, heading):
    """{truncated: the five paper cells} of the truncation table after ``heading``."""
    header = text.split(heading, 1)[1].split("\n\n")[2].splitlines()[0]
    assert header.endswith("| paper: setting | paper: memory % | formula on the paper's tensor: memory % | "
                           "paper: E_total (°) | paper: rating |")
    return {r[0]: r[-5:] for r in _rows(text, heading)}


def test_the_packaged_paper_tables_are_the_shared_copy(mocap_dir):
    shared = mocap_dir.parent / "paper"
    if not shared.is_dir():
        pytest.skip(f"{shared}: the paper's tables are not shared here")
    for ours, theirs in (("paper_tables.tsv", "tables.tsv"), ("paper_table4.tsv", "table4.tsv")):
        packaged = (Path(paper.__file__).parent / ours).read_text(encoding="utf-8").splitlines()
        assert [line for line in packaged if not line.startswith("#")] == \
            (shared / theirs).read_text(encoding="utf-8").splitlines()


def test_the_memory_formula_gives_every_printed_memory_but_one_slip():
    rows = paper.paper_rows()
    assert len(rows) == 65 and {r.table for r in rows} == {1, 2, 3}
    slips = []
    for row in rows:
        digits = len(row.memory_percent.split(".")[1]) if "." in row.memory_percent else 0
        if abs(row.formula_memory_percent() - float(row.memory_percent)) > 0.5 * 10.0 ** -digits:
            slips.append((row.table, row.core_dims))
    # Table 2's first row prints 18 875.5669 % as "18.775" (README's slips)
    assert slips == [(2, "8449x5x3x3")]
    assert rows[0].formula_memory_percent() == pytest.approx(12000.0)
    assert paper.PAPER_TENSORS[2].frame_dof == (71, 119, 5, 3, 3)
    assert paper.PAPER_TENSORS[2].data == (8449, 5, 3, 3)
    assert paper.PAPER_TENSORS[1].data == (7140, 5, 4, 3)


def test_counterparts_take_the_same_rank_or_the_same_fraction():
    grab = {"data": 15, "actor": 5, "style": 1, "repetition": 3}
    row = paper.paper_counterpart("data", {"data": 13}, grab, "grab")
    assert (row.table, row.setting(), row.e_total) == (2, "Table 2 grab: data 40 of 45", "1.2632")
    row = paper.paper_counterpart("data", {"data": 13}, grab, "walk")  # 52 of 60 is 13 of 15 exactly
    assert (row.table, row.setting(), row.e_total) == (1, "Table 1 walk: data 52 of 60", "0.0634")
    assert paper.paper_counterpart("data", {}, grab, "grab").setting() == "Table 2 grab: full rank (data 45 of 45)"
    # natural modes: Table 1 only, same rank at the same size, the same fraction with fewer values
    assert paper.paper_counterpart("data", {"actor": 4}, grab, "grab").setting() == "Table 1 walk: actor 4 of 5"
    three = dict(grab, actor=3)
    assert paper.paper_counterpart("data", {"actor": 2}, three, "walk").setting() == "Table 1 walk: actor 3 of 5"
    two_styles = dict(grab, style=2)
    assert paper.paper_counterpart("data", {"style": 1}, two_styles).setting() == "Table 1 walk: style 2 of 4"
    # frame x DOF: Table 2's DOF rows (no walk DOF-only row), Table 1's frame+dof rows of 95 frames
    frames = {"frame": 64, "dof": 119, "actor": 5, "style": 1, "repetition": 3}
    row = paper.paper_counterpart("frame_dof", {"dof": 61}, frames, "walk")
    assert (row.setting(), row.memory_percent) == ("Table 2 grab: dof 61 of 119", "54.5069")
    row = paper.paper_counterpart("frame_dof", {"frame": 18, "dof": 91}, frames, "walk")
    assert (row.setting(), row.memory_percent) == ("Table 1 walk: frame 26 of 95, dof 91 of 119", "22.8968")
    assert paper.paper_counterpart("frame_dof", {"dof": 60}, frames, "grab") is None
    assert paper.paper_counterpart("frame_dof", {"actor": 4}, frames, "walk") is None  # data layout only
    assert paper.paper_counterpart("frame_dof", {}, frames, "grab") is None
    settings = paper.paper_settings("data", grab, ["data", "actor", "repetition"], "grab")
    assert {"data": 13} in settings and {"actor": 1} in settings and {"style": 1} not in settings
    assert all(r.table != 3 for s in settings for r in [paper.paper_counterpart("data", s, grab, "grab")])


def test_the_papers_visibility_threshold_splits_its_ratings():
    thresholds = paper.paper_visibility_thresholds()
    for table in (1, 2):
        rows = [r for r in paper.paper_rows() if r.table == table]
        threshold = thresholds[f"Table {table} {paper.PAPER_TENSORS[table].motion_class}"]
        assert threshold in {float(r.e_total) for r in rows}
        below = [r.grade >= paper.BELOW_GOOD_GRADE for r in rows if float(r.e_total) < threshold]
        above = [r.grade >= paper.BELOW_GOOD_GRADE for r in rows if float(r.e_total) >= threshold]
        assert np.mean(below) < 0.5 < np.mean(above) and all(above)


def test_report_sets_the_papers_rows_beside_ours(report):
    _, text = report
    notes = text.split("## Our tensors and the paper's", 1)[1].split("\n## ", 1)[0]
    assert "71 x 119 x 5 x 3 x 3" in notes and "8449 x 5 x 3 x 3" in notes and "7497 x 4 x 1 x 3" in notes
    assert "n/a" not in text and "not available" not in text
    assert _rows(text, "## Tensors")[0][4] == "walking, raw vectors (the paper's cosine)"
    by_setting = {r.setting(): r for r in paper.paper_rows()}
    counted = 0
    for heading in ("### Data layout", "### Frame x DOF layout ("):
        for truncated, (setting, memory, formula, error, rating) in _paper_columns(text, heading).items():
            if setting == "-":
                continue
            row = by_setting[setting]
            assert (memory, error, rating) == (row.memory_percent, row.e_total, row.visual_rating)
            assert float(formula) == pytest.approx(memory_percent(row.shape, row.core), abs=5e-5)
            counted += 1
    assert counted >= 20
    data = _paper_columns(text, "### Data layout")
    motions = int(re.search(r"data mode truncated to the\s+(\d+) motions", text).group(1))
    assert motions == 9    # 8 of 9 motions: 53 of 60 is the nearest fraction (52 and 50 round to 8 too)
    assert data["data 8"][0] == "Table 1 walk: data 53 of 60" and data["data 6"][0] == "Table 1 walk: data 40 of 60"
    assert data["actor 2"][0] == "Table 1 walk: actor 3 of 5"   # 3 actors here: the same fraction
    technical = _paper_columns(text, "### Frame x DOF layout (")
    assert technical["dof 61"][:2] == ["Table 2 grab: dof 61 of 119", "54.5069"]
    assert all(v[0] == "-" for v in _paper_columns(text, "### Frame x DOF layout: natural modes").values())
    # the summary: every comparable row once, ours at both warping costs, a sentence outside the band
    summary = _rows(text, "## Ours ÷ the paper's")
    assert len(summary) == counted
    for tensor, ours, setting, error, raw, ratio, default, default_ratio, why in summary:
        if ratio not in ("-", "∞"):
            assert float(error) >= 0.01 or float(raw) >= 0.01
            assert float(ratio) == pytest.approx(float(raw) / float(error), rel=0.01, abs=0.006)
            assert (0.8 <= float(ratio) <= 1.25) == (why == "")
        assert float(default) >= 0
    assert any(why.startswith("Ours higher") for *_, why in summary)


def test_report_sets_table_4_beside_the_papers_times(report):
    _, text = report
    rows = _rows(text, "### Table 4 beside the paper's")
    assert [(r[0], r[1], r[4], r[5]) for r in rows] == [
        ("119x2280", "0.636", "95x119x4x3x2", "5.675"), ("95x2280", "0.621", "95x95x4x3x2", "4.968"),
        ("80x2280", "0.615", "95x80x4x3x2", "4.461"), ("5x2280", "0.600", "95x5x4x3x2", "2.295")]
    for row in rows:
        assert float(row[2].split(" / ")[0]) > 0 and float(row[6].split(" / ")[0]) > 0
