"""Release a course notebook, grade a submission the way an instructor does, and read the report.

The submission here is the solution itself, so it earns full marks. `grade` runs each kernel
under bubblewrap; without it, this example falls back to `check`, the students' command.
Run: python examples/grade.py [OUT_DIR]
"""

import shutil
import sys
import tempfile
from pathlib import Path

from robotraj_gym.grading import SandboxUnavailableError, check, grade, student_notebook

root = Path(__file__).resolve().parents[1]
solution = root / "solutions" / "03_lspb.ipynb"
out = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="robotraj-grade-"))

released = student_notebook(solution)  # what students get: solutions and hidden tests removed
print(f"the released 03_lspb has {len(released.cells)} cells")

submission = out / "submissions" / "alice.ipynb"
submission.parent.mkdir(parents=True, exist_ok=True)
shutil.copy(solution, submission)
try:
    run = grade([submission], solution, out / "graded", progress=False)
    for r in run.results:
        print(f"{r['key']}: {r['score']:g} / {r['max_score']:g}; report in {out / 'graded'}")
except SandboxUnavailableError as exc:
    print("grade needs bubblewrap here:", exc)
    result = check(submission)
    print(f"check (public tests only): {result.score:g} / {result.max_score:g}")
