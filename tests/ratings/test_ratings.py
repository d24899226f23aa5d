"""Rating sessions and ratings against E_mot (motion_tensor.ratings, issue 15 core)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motion_tensor.errors import FileWriteError, MotionTensorError
from motion_tensor.ratings import (
    CANNOT_TELL, CSV_COLUMNS, RATING_SCALE, RatingRow, analyse_ratings, grade_of, import_ratings,
    load_session, model_clips, parse_rank_setting, parse_rank_settings, parse_rating, rating_session,
    read_ratings_csv, session_rows, visibility_threshold, write_ratings_analysis, write_ratings_csv,
    SHEET_COLUMNS, SheetRow, key_path, read_rating_sheet, write_rating_sheet,
)

ROOT = Path(__file__).resolve().parents[2]
SIZES = {"frame": 60, "dof": 119, "actor": 3, "style": 2, "repetition": 2}
SETTINGS = [{"frame": 12, "dof": 16}, {"frame": 32, "dof": 60}, {"actor": 2}]
CLIPS = ["walk", "jump", "grab", "kick"]


@pytest.fixture(scope="module")
def model():
    from motion_tensor.synthetic import synthetic_motions
    from motion_tensor.tensor import build_tensor
    from motion_tensor.tensor.model import MotionModel
    return MotionModel(build_tensor(synthetic_motions(n_actors=3, n_styles=2, n_repetitions=2), align=None))


# -- rank settings ------------------------------------------------------------------

def test_rank_settings_are_read_leniently():
    text = " frame=12 dof=16;frame = 32 , dof=60;\nactor=2 ; "
    assert parse_rank_settings(text, SIZES) == SETTINGS
    assert parse_rank_setting("dof=26,frame=30", SIZES) == {"dof": 26, "frame": 30}


def test_rank_settings_take_the_bounds_of_a_model(model):
    assert model.full_ranks["actor"] == 3
    assert parse_rank_settings("actor=3; dof=119", model) == [{"actor": 3}, {"dof": 119}]
    with pytest.raises(MotionTensorError, match="actor takes 1 to 3"):
        parse_rank_settings("actor=4", model)


@pytest.mark.parametrize("text, message", [
    ("frame=12 dof=16; frame=12 frame=16", r"setting 2 'frame=12 frame=16' gives frame twice"),
    ("dof=200", r"setting 1: rank dof=200 is out of range: dof takes 1 to 119"),
    ("dof=0", r"dof takes 1 to 119"),
    ("pose=3", r"setting 1 names mode 'pose'; the model's modes are frame, dof, actor, style, repetition"),
    ("frame=twelve", r"rank of frame must be a whole number, got 'twelve'"),
    ("frame 12", r"expected mode=rank items"),
    ("actor=2; actor=2", r"setting 2 \(actor=2\) repeats setting 1"),
    (" ; ", r"expected settings such as"),
])
def test_bad_rank_settings_are_refused_saying_what_is_allowed(text, message):
    with pytest.raises(MotionTensorError, match=message):
        parse_rank_settings(text, SIZES)


def test_echoed_input_is_capped():
    with pytest.raises(MotionTensorError) as caught:
        parse_rank_settings("frame=" + "x" * 5000, SIZES)
    assert len(str(caught.value)) < 120 and "..." in str(caught.value)
    with pytest.raises(MotionTensorError) as caught:
        parse_rank_settings("dof=" + "9" * 5000, SIZES)
    assert len(str(caught.value)) < 120 and "dof takes 1 to 119" in str(caught.value)


# -- session plans ------------------------------------------------------------------

def _plan(session):
    return [(e.clip, tuple(e.ranks.items()), e.original_side) for e in session.entries]


def test_a_session_rates_every_pair_once_in_an_order_the_seed_decides():
    session = rating_session(CLIPS, SETTINGS, seed=11, rater="ann")
    pairs = [(e.clip, tuple(e.ranks.items())) for e in session.entries]
    assert sorted(pairs) == sorted((c, tuple(r.items())) for c in CLIPS for r in SETTINGS)
    assert len(set(pairs)) == 12
    assert _plan(rating_session(CLIPS, SETTINGS, seed=11)) == _plan(session)
    orders = {tuple(p[:2] for p in _plan(rating_session(CLIPS, SETTINGS, seed=s))) for s in range(10)}
    assert len(orders) == 10
    assert pairs != [(c, tuple(r.items())) for c in CLIPS for r in SETTINGS]  # shuffled
    assert (session.rater, session.seed, session.blind, session.n_rated) == ("ann", 11, True, 0)
    assert session.progress(6) == "7 / 12"


def test_blind_sessions_put_the_original_on_either_side_equally_often():
    for seed in range(20):
        sides = [e.original_side for e in rating_session(CLIPS, SETTINGS, seed=seed).entries]
        assert sides.count("A") == sides.count("B") == 6
        odd = [e.original_side for e in rating_session(CLIPS[:3], SETTINGS, seed=seed).entries]
        assert abs(odd.count("A") - odd.count("B")) == 1
    # the side of one pair is not fixed: across seeds the original of walk at actor=2 shows on both
    sides_of_pair = {next(e.original_side for e in rating_session(CLIPS, SETTINGS, seed=s).entries
                          if e.clip == "walk" and e.ranks == {"actor": 2}) for s in range(20)}
    assert sides_of_pair == {"A", "B"}
    assert {e.original_side for e in rating_session(CLIPS, SETTINGS, blind=False, seed=1).entries} == {"A"}


def test_a_session_of_a_model_rates_all_its_clips_by_default(model):
    clips = model_clips(model)
    assert clips == [str(name) for name in model.tensor.names.ravel()] and len(clips) == 12
    session = rating_session(None, [{"actor": 2}, {"dof": 30}], seed=4, model=model)
    assert sorted(e.clip for e in session.entries) == sorted(clips * 2)


def test_a_session_without_a_seed_records_the_one_it_drew():
    session = rating_session(CLIPS, SETTINGS)
    assert _plan(rating_session(CLIPS, SETTINGS, seed=session.seed)) == _plan(session)


def test_bad_session_input_is_refused(model):
    with pytest.raises(MotionTensorError, match="listed twice"):
        rating_session(["walk", "walk"], SETTINGS, seed=1)
    with pytest.raises(MotionTensorError, match="repeats setting 1"):
        rating_session(CLIPS, [{"actor": 2}, {"actor": 2}], seed=1)
    with pytest.raises(MotionTensorError, match="needs clips and rank settings"):
        rating_session([], SETTINGS, seed=1)
    with pytest.raises(MotionTensorError, match="needs the clips, or the model"):
        rating_session(None, SETTINGS, seed=1)
    clip = str(model.tensor.names[0, 0, 0])
    with pytest.raises(MotionTensorError,
                       match=r"clip 'walk' is not a recorded clip of the model \(12 clips: SYN_"):
        rating_session([clip, "walk"], SETTINGS, seed=1, model=model)
    with pytest.raises(MotionTensorError,
                       match="setting 1: rank actor=5 is out of range: actor takes 1 to 3"):
        rating_session([clip], [{"actor": 5}], seed=1, model=model)


def test_session_json_round_trip_and_validation(tmp_path):
    session = rating_session(CLIPS, SETTINGS, seed=5, rater="ann")
    session.entries[3].rating, session.entries[3].seconds_watched = "GOOD", 12.5
    path = tmp_path / "session.json"
    session.save(path)
    stored = json.loads(path.read_text(encoding="utf-8"))
    assert stored["entries"][0] == {"clip": session.entries[0].clip, "ranks": session.entries[0].ranks,
                                    "original_side": session.entries[0].original_side,
                                    "rating": None, "seconds_watched": 0.0}
    assert load_session(path) == session
    stored["entries"][1]["original_side"] = "C"
    path.write_text(json.dumps(stored), encoding="utf-8")
    with pytest.raises(MotionTensorError, match=r"session.json: entry 2: original_side must be 'A' or 'B'"):
        load_session(path)
    stored["entries"][1] = dict(stored["entries"][0])
    path.write_text(json.dumps(stored), encoding="utf-8")
    with pytest.raises(MotionTensorError, match="entry 2 repeats entry 1"):
        load_session(path)
    path.write_text("{not json", encoding="utf-8")
    with pytest.raises(MotionTensorError, match=r"session.json:1: the session is not JSON: .*\(column 2\)"):
        load_session(path)
    with pytest.raises(FileWriteError, match="does not exist"):
        session.save(tmp_path / "missing" / "session.json")
    assert not (tmp_path / "missing").exists()


# -- the ratings CSV ----------------------------------------------------------------

def test_the_scale_is_the_papers_six_grades_and_cannot_tell():
    assert [name for _, name, _ in RATING_SCALE] == ["Excellent", "Very Good", "Good", "Satisfying",
                                                      "Sufficient", "Poor"]
    assert [grade_of(key) for key, _, _ in RATING_SCALE] == [1, 2, 3, 4, 5, 6]
    assert grade_of(CANNOT_TELL[0]) is None
    for text, key in [("1", "EXCELLENT"), (" very good ", "VERY_GOOD"), ("Very_Good", "VERY_GOOD"),
                      ("6", "POOR"), ("poor", "POOR"), ("Cannot tell", "CANNOT_TELL"),
                      ("cannot_tell", "CANNOT_TELL")]:
        assert parse_rating(text) == key
    for bad in ("0", "7", "3.5", "great"):
        with pytest.raises(MotionTensorError, match="expected a grade 1 to 6"):
            parse_rating(bad)


def _rows():
    return [RatingRow("ann", "walk", {"frame": 12, "dof": 16}, 5.5, 1.25, "A", "GOOD", 14.0),
            RatingRow("ann", "jump, high", {"actor": 2}, 87.4125, 0.0625, "B", "CANNOT_TELL", 3.5),
            RatingRow("bob", "grab", {"actor": 2}, None, None, None, None, None)]


def test_ratings_csv_round_trip(tmp_path):
    path = tmp_path / "ratings.csv"
    write_ratings_csv(path, _rows())
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0] == ",".join(CSV_COLUMNS)
    assert lines[1] == "ann,walk,frame=12 dof=16,5.5000,1.25,A,3,14.0"
    assert lines[2] == 'ann,"jump, high",actor=2,87.4125,0.0625,B,cannot tell,3.5'
    assert lines[3] == "bob,grab,actor=2,,,,,"
    rows = read_ratings_csv(path)
    assert rows == _rows()
    assert [r.where for r in rows] == [f"{path}:2", f"{path}:3", f"{path}:4"]
    assert [r.grade for r in rows] == [3, None, None]


def test_columns_may_come_in_any_order(tmp_path):
    path = tmp_path / "ratings.csv"
    path.write_text("rating,clip,ranks,rater,e_mot,memory_percent,original_side,seconds_watched\n"
                    "excellent,walk,dof=16,ann,0.5,2,b,\n", encoding="utf-8")
    assert read_ratings_csv(path) == [RatingRow("ann", "walk", {"dof": 16}, 2.0, 0.5, "B", "EXCELLENT", None)]


@pytest.mark.parametrize("header, row, message", [
    ("rater,clip,ranks,memory_percent,e_mot,original_side,rating,seconds_watched,comment", "",
     r"ratings.csv:1: unknown column 'comment'; expected the columns rater, clip"),
    ("rater,clip,ranks,memory_percent,e_mot,rating", "",
     r"ratings.csv:1: missing columns 'original_side', 'seconds_watched'"),
    (",".join(CSV_COLUMNS), "ann,walk,dof=16,5,0.5,A,7,1",
     r"ratings.csv:3: rating '7': expected a grade 1 to 6"),
    (",".join(CSV_COLUMNS), "ann,walk,dof=16,5,0.5,left,2,1",
     r"ratings.csv:3: original_side must be A or B, got 'left'"),
    (",".join(CSV_COLUMNS), "ann,walk,dof=16,5,-0.5,A,2,1",
     r"ratings.csv:3: e_mot must be a number >= 0, got '-0.5'"),
    (",".join(CSV_COLUMNS), "ann,walk,dof=16 dof=3,5,0.5,A,2,1",
     r"ratings.csv:3: ranks 'dof=16 dof=3' gives dof twice"),
    (",".join(CSV_COLUMNS), "ann,walk,dof=16,5,0.5,A,2",
     r"ratings.csv:3: 7 cells, expected 8"),
])
def test_bad_csv_is_refused_naming_the_line(tmp_path, header, row, message):
    path = tmp_path / "ratings.csv"
    path.write_text(f"{header}\nann,grab,dof=16,5,0.25,A,1,2\n{row}\n", encoding="utf-8")
    with pytest.raises(MotionTensorError, match=message):
        read_ratings_csv(path)


# -- sessions and CSV together ------------------------------------------------------

def test_session_rows_carry_memory_and_the_papers_e_mot(model):
    clips = [str(name) for name in model.tensor.names.ravel()[[0, 5]]]
    full = {"frame": 60, "dof": 119}
    session = rating_session(clips, [{"frame": 8, "dof": 10}, full], seed=2, rater="ann", model=model)
    rows = session_rows(session, model)
    assert [(r.clip, r.ranks, r.original_side) for r in rows] == \
        [(e.clip, e.ranks, e.original_side) for e in session.entries]
    cells = {str(model.tensor.names[c]): c for c in model.tensor.cells()}
    for row in rows:
        truncated = model.truncate(row.ranks)
        assert row.memory_percent == truncated.memory_percent()
        original = model.tensor.motion(cells[row.clip])
        reconstruction = truncated.reconstruct(cells[row.clip])
        joints = original.skeleton.rotating_joints()
        q, r = original.rotations[:, joints], reconstruction.rotations[:, joints]
        r = r / np.linalg.norm(r, axis=-1, keepdims=True)
        by_hand = np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(q * r, axis=-1)), 0, 1))).mean()
        # arccos near 1 loses digits: |d angle| <= 2 sqrt(2 eps) rad at a dot product of 1
        assert row.e_mot == pytest.approx(by_hand, abs=np.degrees(4 * np.sqrt(np.finfo(float).eps)))
    exact = max(r.e_mot for r in rows if r.ranks == full)
    assert exact < 1e-6 * min(r.e_mot for r in rows if r.ranks != full)


def test_the_raters_sheet_gives_nothing_away_and_goes_back_into_the_session(tmp_path):
    session = rating_session(CLIPS, SETTINGS, seed=3, rater="ann")
    sheet = tmp_path / "session" / "sheet.csv"
    sheet.parent.mkdir()
    write_rating_sheet(sheet, session)
    lines = sheet.read_text(encoding="utf-8").splitlines()
    assert lines == [",".join(SHEET_COLUMNS)] + [f"{k},," for k in range(1, 13)]
    text = sheet.read_text(encoding="utf-8")
    assert not any(word in text for word in CLIPS + ["frame", "dof", "actor", "A", "B", "ann"])
    assert key_path(sheet.parent) == tmp_path / "session.key.json"
    assert key_path(str(sheet.parent) + "/") == tmp_path / "session.key.json"
    # the rater fills in the grade and the seconds watched of every pair, in any row order
    filled = [lines[0]] + [f"{k},{k % 6 + 1},{k}.5" for k in range(12, 0, -1)]
    sheet.write_text("\n".join(filled) + "\n", encoding="utf-8")
    assert read_rating_sheet(sheet)[0] == SheetRow(12, RATING_SCALE[0][0], 12.5)
    rated = import_ratings(session, sheet)
    assert [grade_of(e.rating) for e in rated.entries] == [k % 6 + 1 for k in range(1, 13)]
    assert [e.seconds_watched for e in rated.entries] == [k + 0.5 for k in range(1, 13)]
    assert _plan(rated) == _plan(session) and session.n_rated == 0 and rated.n_rated == 12


@pytest.mark.parametrize("row, message", [
    ("13,2,1", r"sheet.csv:3: pair 13 is not in the session, which has pairs 1 to 12"),
    ("1,3,1", r"sheet.csv:3: pair 1 is rated again \(first at .*sheet.csv:2\)"),
    ("first,3,1", r"sheet.csv:3: pair must be a pair number 1, 2, ..., got 'first'"),
    ("2,great,1", r"sheet.csv:3: rating 'great': expected a grade 1 to 6"),
    ("2,3", r"sheet.csv:3: 2 cells, expected 3"),
])
def test_a_bad_sheet_is_refused_naming_the_line_and_nothing_is_taken(tmp_path, row, message):
    session = rating_session(CLIPS, SETTINGS, seed=3, rater="ann")
    sheet = tmp_path / "sheet.csv"
    sheet.write_text(f"pair,rating,seconds_watched\n1,1,2\n{row}\n", encoding="utf-8")
    with pytest.raises(MotionTensorError, match=message):
        import_ratings(session, sheet)
    assert session.n_rated == 0


def test_importing_refuses_rows_that_contradict_the_session_and_changes_nothing(tmp_path):
    session = rating_session(CLIPS, SETTINGS, seed=3, rater="ann")
    rows = session_rows(session)
    for row in rows:
        row.rating = "GOOD"
    path = tmp_path / "ratings.csv"
    cases = [
        (lambda rs: rs.__setitem__(4, RatingRow("ann", "swim", {"actor": 2}, None, None, None, "GOOD", None)),
         r"ratings.csv:6: swim at actor=2 is not a pair of the session"),
        (lambda rs: rs.append(rs[1]), r"ratings.csv:14: .* is rated again \(first at .*ratings.csv:3\)"),
        (lambda rs: setattr(rs[2], "original_side", "B" if rs[2].original_side == "A" else "A"),
         r"ratings.csv:4: original_side . contradicts the session"),
        (lambda rs: setattr(rs[0], "rater", "bob"),
         r"ratings.csv:2: rater 'bob' is not the session's rater 'ann'"),
    ]
    for change, message in cases:
        changed = [RatingRow(**{k: getattr(r, k) for k in ("rater", "clip", "ranks", "memory_percent",
                                                           "e_mot", "original_side", "rating",
                                                           "seconds_watched")}) for r in rows]
        change(changed)
        write_ratings_csv(path, changed)
        with pytest.raises(MotionTensorError, match=message):
            import_ratings(session, path)
    assert session.n_rated == 0


# -- analysis -----------------------------------------------------------------------

def _graded(e_mots, grades, ranks=None):
    return [RatingRow("ann", f"clip{k}", ranks or {"dof": 10 + k % 2}, 10.0, e, "A",
                      RATING_SCALE[g - 1][0], 5.0) for k, (e, g) in enumerate(zip(e_mots, grades))]


def test_analysis_of_a_monotone_table():
    e_mots = [0.1 * k for k in range(1, 13)]
    grades = [1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6]
    rows = _graded(e_mots, grades) + [
        RatingRow("ann", "x", {"dof": 10}, 10.0, 9.0, "A", "CANNOT_TELL", 1.0),
        RatingRow("ann", "y", {"dof": 11}, 10.0, 0.0, "B", None, None)]
    analysis = analyse_ratings(rows)
    # Spearman by hand: Pearson's r of the ranks, ties sharing their mean rank
    rank_e = np.arange(1, 13.0)
    rank_g = np.repeat(np.arange(1.5, 12, 2.0), 2)
    by_hand = np.sum((rank_e - rank_e.mean()) * (rank_g - rank_g.mean())) / \
        np.sqrt(np.sum((rank_e - rank_e.mean()) ** 2) * np.sum((rank_g - rank_g.mean()) ** 2))
    # = 140 / sqrt(143 * 140): sums of squared rank deviations 143 (E_mot) and 140 (tied grades)
    assert by_hand == pytest.approx(np.sqrt(140 / 143), rel=1e-12)
    assert analysis.rho == pytest.approx(by_hand, rel=1e-12)
    # two-sided p of t = rho sqrt((n - 2) / (1 - rho^2)) = sqrt(1400 / 3) on n - 2 = 10 degrees of freedom
    from scipy.stats import t as student_t
    assert analysis.p_value == pytest.approx(2 * student_t.sf(np.sqrt(1400 / 3), 10), rel=1e-9)
    assert analysis.threshold == pytest.approx(0.5)  # the first grade 3
    assert (analysis.n_rows, len(analysis.points), analysis.n_cannot_tell, analysis.n_unrated) == \
        (14, 12, 1, 1)
    dof10, dof11 = sorted(analysis.settings, key=lambda s: s.ranks)
    assert (dof10.ranks, dof10.n_rows, dof10.n_rated, dof10.n_cannot_tell, dof10.n_unrated) == \
        ("dof=10", 7, 6, 1, 0)
    assert (dof11.n_rows, dof11.n_rated, dof11.n_unrated) == (7, 6, 1)
    assert dof10.mean_grade == pytest.approx(np.mean(grades[0::2]))
    assert dof10.rho == pytest.approx(1.0) and dof11.rho == pytest.approx(1.0)
    assert (dof10.e_mot_min, dof10.e_mot_max) == (pytest.approx(0.1), 9.0)
    assert analyse_ratings(rows, seen_from_grade=2).threshold == pytest.approx(0.3)


def test_few_ratings_get_the_exact_p_value_of_rho():
    # four pairs in order: 1 of the 4! pairings reaches rho = 1, one rho = -1: p = 2 / 24
    ordered = analyse_ratings(_graded([0.1, 0.2, 0.3, 0.4], [1, 2, 3, 4], {"dof": 10}))
    assert ordered.rho == 1.0 and ordered.p_value == pytest.approx(2 / 24, rel=1e-12)
    assert ordered.settings[0].p_value == pytest.approx(2 / 24, rel=1e-12)
    # 3 points with a tie: pairings of grades (1, 2, 2) give rho 0.866 for 2 of 6, -0.866 for 2 of 6
    tied = analyse_ratings(_graded([0.1, 0.2, 0.3], [1, 2, 2], {"dof": 10}))
    assert tied.rho == pytest.approx(np.sqrt(3) / 2) and tied.p_value == pytest.approx(2 / 3)


def test_the_threshold_follows_the_majority_not_a_single_grade():
    e = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]
    # one early "small differences" among "no difference": the monotone share there is 1/3
    assert visibility_threshold(e, [1, 1, 3, 1, 1, 3, 3, 3]) == 3.0
    # one late "no difference" among differences: pooled with them (3/4 seen) it stays from 2.0
    assert visibility_threshold(e[:7], [1, 1, 2, 3, 3, 3, 1]) == 2.0
    # several raters per pair: at 1.0 two of three see it
    assert visibility_threshold([0.5, 0.5, 1.0, 1.0, 1.0], [1, 2, 3, 4, 1]) == 1.0
    assert visibility_threshold([0.5, 0.5, 1.0, 1.0], [1, 2, 3, 1]) is None  # half is no majority
    assert visibility_threshold(e, [2] * 8) is None
    assert visibility_threshold(e, [4] * 8) == 0.5


def test_analysis_refuses_what_it_cannot_set_against_e_mot():
    rows = _graded([0.5], [2])
    rows[0].e_mot, rows[0].where = None, "r.csv:2"
    with pytest.raises(MotionTensorError, match="r.csv:2: a rating without e_mot"):
        analyse_ratings(rows)
    with pytest.raises(MotionTensorError, match="no ratings"):
        analyse_ratings([])
    few = analyse_ratings(_graded([0.5, 1.0], [1, 3]))
    assert few.rho is None and few.threshold == 1.0


def test_the_analysis_is_written_as_markdown_and_a_plot(tmp_path):
    rows = _graded([0.1 * k for k in range(1, 13)], [1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6])
    markdown = write_ratings_analysis(rows, tmp_path / "out")
    text = markdown.read_text(encoding="utf-8")
    assert "| dof=10 | 10.00 | 6 | 0 | 0 | 0.1 | 1.1 | 3.50 | 1.000 |" in text
    assert "Spearman ρ = 0.989" in text and "from E_mot = 0.5°" in text
    assert "![Ratings against E_mot](ratings.png)" in text
    assert (tmp_path / "out" / "ratings.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (tmp_path / "file").write_text("", encoding="utf-8")
    with pytest.raises(FileWriteError, match=r"cannot write .*file/sub: cannot make the folder"):
        write_ratings_analysis(rows, tmp_path / "file" / "sub")


def test_the_ratings_command_writes_the_analysis(tmp_path):
    path = tmp_path / "ratings.csv"
    write_ratings_csv(path, _graded([0.2, 0.4, 0.6, 0.8, 1.0, 1.2], [1, 2, 2, 3, 5, 6]))
    out = tmp_path / "analysis"
    done = subprocess.run([sys.executable, "-m", "motion_tensor", "ratings", str(path), "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "6 ratings (6 graded, 0 cannot tell, 0 unrated), 2 rank settings" in done.stdout
    assert "difference seen (grade 3+) from E_mot = 0.8 deg" in done.stdout
    assert "| dof=10 |" in (out / "ratings.md").read_text(encoding="utf-8")
    assert (out / "ratings.png").stat().st_size > 1000
    bad = tmp_path / "bad.csv"
    bad.write_text("rater,clip,rank\n", encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "motion_tensor", "ratings", str(bad), "--out",
                           str(tmp_path / "none")], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "unknown column 'rank'" in done.stderr
    assert not (tmp_path / "none").exists()
