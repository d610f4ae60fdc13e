"""What a study hands back to ``gekko-tow reproduce``, which assembles the studies into one report."""
from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd


@dataclass(frozen=True)
class StudyResult:
    """One study's outcome, returned by ``run(out_dir, *, quick, jobs)`` of each study module.

    ``markdown`` is the study's report section; it links its figures by bare
    file name (relative to the study's output folder), and ``figures`` lists
    those names so the combined report can re-root the links.  ``ok`` is
    False when a case failed; ``failures`` says which, with the solver status.
    """

    name: str
    table: pd.DataFrame
    markdown: str
    figures: list[str] = field(default_factory=list)
    ok: bool = True
    failures: list[str] = field(default_factory=list)
