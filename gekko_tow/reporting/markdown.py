"""Writing study outputs: Markdown tables and all-or-nothing output directories."""
from __future__ import annotations

import contextlib
import shutil
import tempfile
from pathlib import Path
from typing import Iterator, Mapping

import numpy as np
import pandas as pd

from ..checks import typed_arguments

MISSING = "—"  # a cell with no value (a failed case's iterations, a paper number that does not exist)


def _cell(value, digits: int) -> str:
    if value is None or value is pd.NA or (isinstance(value, (float, np.floating)) and np.isnan(value)):
        return MISSING
    if isinstance(value, (float, np.floating)):
        if not np.isfinite(value):
            return str(value)
        magnitude = abs(value)
        if magnitude != 0 and (magnitude >= 1e5 or magnitude < 10 ** -digits):
            return f"{value:.{digits}g}"
        return f"{value:.{digits}f}"
    if isinstance(value, tuple):
        return "(" + ", ".join(_cell(v, 1) for v in value) + ")"
    return str(value)


@typed_arguments
def markdown_table(table: pd.DataFrame, headers: Mapping[str, str] | None = None,
                   digits: int = 2) -> str:
    """A GitHub Markdown table of ``table``.

    Floats get ``digits`` decimals (general format for the very large and very small, so no
    number prints as 0.00 or as a row of digits); integers (also nullable ``Int64``) print as
    integers; tuples print as rounded vectors; a missing value (NaN, None, ``pd.NA``) as ``—``.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows to print.
    headers : Mapping of str to str or None
        Column → header; when given, only these columns, in this order.
    digits : int
        Decimals of float cells.

    Returns
    -------
    str
        The table, one row per line.
    """
    headers = dict(headers) if headers else {c: c for c in table.columns}
    lines = ["| " + " | ".join(headers.values()) + " |", "|" + "---|" * len(headers)]
    # Column by column: a row of an all-numeric table would turn its integers into floats.
    for row in zip(*(table[c] for c in headers)):
        lines.append("| " + " | ".join(_cell(value, digits) for value in row) + " |")
    return "\n".join(lines)


@contextlib.contextmanager
def staged_output(out_dir) -> Iterator[Path]:
    """Yield a scratch directory beside ``out_dir``; move its files in only on success.

    An error or Ctrl-C inside the block leaves ``out_dir`` as it was, so a failed run never
    leaves half a set of outputs that look complete.

    Parameters
    ----------
    out_dir : str or os.PathLike
        The final directory (created if need be; files of the same names are replaced).

    Yields
    ------
    pathlib.Path
        The scratch directory to write into.
    """
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}-", dir=out_dir.parent))
    try:
        yield scratch
        out_dir.mkdir(exist_ok=True)
        # a saved result's index (result.json, flight.json) last: it is read only once its tables are in
        for path in sorted(scratch.iterdir(), key=lambda p: p.suffix == ".json"):
            target = out_dir / path.name
            if target.is_dir():
                shutil.rmtree(target)
            path.replace(target)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
