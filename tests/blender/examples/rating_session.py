"""MotionTensor headless: a blind rating session rendered to videos, rated, exported and analysed.

    blender --background --python rating_session.py -- OUT_FOLDER

The MotionTensor extension must be installed and enabled.  The script builds
the demo model from the procedural clip set, renders a blind session of 2
clips x 3 rank settings (for the rater one video per pair and a sheet of pair
numbers, the key beside them), fills the sheet as a rater would, imports it,
exports the ratings with E_mot and analyses them.
"""
import csv
import sys
from pathlib import Path

import bpy

sys.path.insert(0, str(Path(__file__).parent))
from demo_model import build_demo_model, extension_core  # noqa: E402  (demo_model.py, beside this script)

out = Path(sys.argv[sys.argv.index("--") + 1])
out.mkdir(parents=True, exist_ok=True)

# 1. The demo model: the procedural clip set written as BVH, imported, labelled and built.
settings = build_demo_model(out)
core = extension_core()
print(f"model {settings.tensor_shape}")

# 2. A blind session of 2 clips x 3 rank settings, rendered: the rater's folder session/ holds pair_01.mp4 ...
#    and sheet.csv (pair numbers, empty rating columns); the key goes beside it, session.key.json.
clips = [settings.clips[0].name, settings.clips[-1].name]
bpy.ops.motion_tensor.start_rating_session(clips=", ".join(clips), ranks="frame=6 dof=6; frame=20 dof=24; actor=1",
                                           rater="demo", seed=15)
bpy.ops.motion_tensor.render_rating_session(directory=str(out / "session"), resolution=96)

# 3. The rater watches the videos and fills in sheet.csv.  Here a stand-in rater grades by the rank
#    setting, which it reads from the key (a real rater sees only the videos).
key = core.load_session(core.key_path(out / "session"))
grades = {"frame=20 dof=24": 1, "frame=6 dof=6": 3, "actor=1": 5}
with open(out / "session" / "sheet.csv", newline="", encoding="utf-8") as sheet:
    rows = list(csv.DictReader(sheet))
for row in rows:
    ranks = core.ratings.format_ranks(key.entries[int(row["pair"]) - 1].ranks)
    row["rating"], row["seconds_watched"] = grades[ranks], 12.0
with open(out / "rated.csv", "w", newline="", encoding="utf-8") as rated:
    writer = csv.DictWriter(rated, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)

# 4. The sheet joined with the key in the .blend, exported with memory % and E_mot, and set against E_mot.
bpy.ops.motion_tensor.import_ratings(filepath=str(out / "rated.csv"))
bpy.ops.motion_tensor.export_ratings(filepath=str(out / "ratings.csv"))
analysis = core.analyse_ratings(core.read_ratings_csv(out / "ratings.csv"))
markdown = core.ratings.ratings_markdown(analysis, plot_name=None)
(out / "ratings.md").write_text(markdown, encoding="utf-8")
print(markdown, f"With the plot: python -m motion_tensor ratings {out / 'ratings.csv'} --out {out / 'analysis'}")
