"""The study harness: what the paper's studies (``studies/``, installed as ``gekko_tow.studies``)
are written with, under a name of its own so that ``gekko_tow``'s top level holds only what a
user of the library needs.

``import gekko_tow as gt`` then ``gt.study.run_cases(...)`` (loaded on first use), or
``from gekko_tow import study``.  It gathers, from :mod:`gekko_tow.reporting`: running a
study's cases in parallel with failures kept (:mod:`~gekko_tow.reporting.study`), the paper's
tables and the study tables' integer counts (:mod:`~gekko_tow.reporting.summary`), Markdown
tables and all-or-nothing output folders (:mod:`~gekko_tow.reporting.markdown`), the one job
engine (:mod:`~gekko_tow.reporting.jobs`) and the closed-loop flights' report (:mod:`~gekko_tow.reporting.flights`).
"""
from .reporting.flights import flight_table, write_flights
from .reporting.jobs import JobEngine, each, job_batch
from .reporting.markdown import markdown_table, staged_output
from .reporting.study import (
    BEST_HEADERS,
    CONTINUED,
    TABLE_HEADERS,
    Case,
    Outcome,
    StudyResult,
    base_case,
    best_honest,
    best_section,
    case_figures,
    claim,
    comparison_table,
    continue_in_wind,
    honesty_claims,
    interrupts,
    mark_best,
    outcome_table,
    run_cases,
    run_script,
    unsolved_status,
    write_study,
    write_trajectories,
)
from .reporting.summary import integer_counts, paper_results

__all__ = [
    "BEST_HEADERS", "CONTINUED", "TABLE_HEADERS", "Case", "Outcome", "StudyResult", "JobEngine", "base_case",
    "best_honest", "best_section", "case_figures", "claim", "comparison_table", "continue_in_wind",
    "each", "flight_table", "honesty_claims", "integer_counts", "interrupts", "job_batch", "mark_best",
    "markdown_table", "outcome_table", "paper_results", "run_cases", "run_script", "staged_output", "unsolved_status",
    "write_flights", "write_study", "write_trajectories",
]
