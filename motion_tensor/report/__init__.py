"""The paper's tables and plots for real HDM05 tensors, beside the paper's own numbers.

Krüger, Tautges, Müller & Weber, "Multi-Mode Tensor Representation of Motion
Data", JVRB 5(5), 2008, §4.3-4.6.  ``python -m motion_tensor report --data DIR
--out DIR`` builds the tensors

(i)   grabHighR: actor (5) x repetition (3);
(ii)  style {grabHighR, depositFloorR} x actor (5) x repetition (3) -- reaching
      high against reaching low, like the paper's grab styles;
(iii) hopBothLegs1hops and jogLeftCircle4StepsRstart, actor x repetition;
(iv)  per class, every actor with 3 takes x 3 repetitions, at least 12 motions
      where the data has them (the paper's Fig. 5),

and writes ``DIR/report.md`` with

- per tensor, core dimension, core entries, core %, memory % and E_total
  (HOSVD and HOOI) when truncating each mode and pairs of modes, in the data
  layout and the frame x DOF layout (technical and natural modes); every row
  at a setting of the paper's Tables 1-2 carries that row's setting, printed
  memory %, E_total and visual rating (:mod:`motion_tensor.report.paper`, the
  paper's figures kept as reference data) and the memory % the formula gives
  on the paper's tensor;
- a summary, ours ÷ paper per comparable setting, with the paper's raw cosine
  warping and with the default unit-scaled one, and why a ratio is far off;
- the PCA comparison of Fig. 6: multi-mode truncation against PCA components
  (centred and uncentred) at equal memory budgets, with the measured proof
  that DOF-only truncation equals uncentred PCA, the quaternion against the
  Euler representation (§4.4), and, as the paper ran it, the Euler
  representation at equal numbers of components;
- Fig. 5: E_total against the data-mode rank per class;
- Table 4: timings of tensor construction, HOSVD, PCA and reconstruction, and
  PCA and N-mode SVD at the paper's sizes beside its times;
- with ratings CSVs, their analysis, its visibility threshold beside the
  paper's,

plus PNG plots (matplotlib, a report dependency only, not needed in Blender).

The package computes rows (:mod:`.rows`), writes them as Markdown (:mod:`.markdown`) and draws the
plots (:mod:`.figures`); the paper's own figures are :mod:`.paper`'s.

Every tensor of the tables uses the quaternion representation at 30 Hz,
aligned by the paper's preprocessing (orientation filter, multiscale DTW on the
physics features the paper chooses for the class, ``features="auto"``, on the
paper's cosine of the raw vectors, ``group_size=None``, not the library's
default unit-scaled 3-vectors; root normalisation: the first frame facing +x)
to its first clip.  Actors with fewer takes than a tensor needs are left out,
and the report says so.
"""

from .markdown import paper_notes, ratings_section, write_report
from .paper import PAPER_TENSORS, paper_counterpart, paper_rows
from .rows import (FIG5_CLASSES, REPORT_TENSORS, TensorSpec, class_clips, comparison_rows, data_mode_curve,
                   equal_component_rows, paper_size_timings, pca_comparison, representation_rows, timings,
                   truncation_rows)

__all__ = ["TensorSpec", "REPORT_TENSORS", "FIG5_CLASSES", "class_clips", "truncation_rows",
           "pca_comparison", "representation_rows", "equal_component_rows", "data_mode_curve",
           "timings", "paper_size_timings", "write_report", "paper_notes", "paper_counterpart",
           "comparison_rows", "PAPER_TENSORS", "paper_rows", "ratings_section"]
