"""Turning results into evidence: per-case summaries, study tables beside the paper's numbers,
Markdown, and figures (matplotlib, loaded on demand).
"""
