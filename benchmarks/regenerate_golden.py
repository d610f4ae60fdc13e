"""Regenerate ``tests/golden/paper_cases.csv`` on purpose, and print what changed.

The golden table is the regression net of the paper's cases (see ``tests/golden_table.py``):
run this only when a change is meant to move what the golden table checks (Φ_tracking, p_m^0,
a new column; a new formulation, other solver options), read the diff it prints, and commit the new table with a
message that says why the numbers moved.  Every case is solved with its shipped scenario;
a case that fails or breaks its limits stops the script and leaves the table untouched.

    nice -n 5 python benchmarks/regenerate_golden.py [SCENARIO ...]   # default: every paper case
    nice -n 5 python benchmarks/regenerate_golden.py --check [SCENARIO ...]

Naming scenarios re-solves only those rows and keeps the others.  ``--check`` writes nothing:
it solves the cases and exits 1 if one moved outside the tolerances the study tests use.  The
test suite checks the golden rows of the cases its study tests solve anyway; this checks them
all, the knife-edge ``sec5b_wind10_free`` (robust, four starts, ~9 min of CPU) included: run it
before a release.  A scenario with ``[initial] robust = true`` is solved robustly, as shipped.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

import gekko_tow as gt

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
from golden_table import COLUMNS, GOLDEN, deviations, golden_row  # noqa: E402
from mpc_cases import PAPER_CASES  # noqa: E402


def _shown(value) -> str:
    return value if isinstance(value, str) else f"{value:.6g}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", metavar="SCENARIO", help=f"default: {', '.join(PAPER_CASES)}")
    parser.add_argument("--check", action="store_true",
                        help="compare with the golden table and write nothing; exit 1 on a deviation")
    args = parser.parse_args(argv)
    names = args.scenarios or PAPER_CASES
    unknown = [n for n in names if n not in PAPER_CASES]
    if unknown:
        parser.error(f"not a paper case: {', '.join(unknown)}; choose from {', '.join(PAPER_CASES)}")
    old = pd.read_csv(GOLDEN).set_index("scenario") if GOLDEN.exists() else pd.DataFrame()
    new = {}
    for name in names:
        scenario = gt.load_scenario(name)
        try:
            result = (gt.robust_solve(scenario.problem, scenario.tuning).result if scenario.robust
                      else gt.solve_trajectory(scenario.problem, scenario.tuning))
        except gt.SolveError as err:
            print(f"{name}: FAILED{'' if args.check else ', golden table not written'}: {err}", file=sys.stderr)
            return 1
        new[name] = {c: v for c, v in golden_row(name, result).items() if c != "scenario"}
        print(f"{name}: solved in {result.wall_time_s:.1f} s", flush=True)
    if args.check:
        moved = {name: deviations(old.loc[name], row) for name, row in new.items()}
        for name, problems in moved.items():
            print(f"{name}: {'; '.join(problems) or 'within the golden tolerances'}")
        return int(any(moved.values()))
    table = {n: dict(old.loc[n]) for n in old.index if n not in new} | new
    frame = pd.DataFrame([{"scenario": n, **table[n]} for n in PAPER_CASES if n in table])
    for name, row in new.items():
        if name not in old.index:
            print(f"{name}: new row")
            continue
        changes = [f"{c} {_shown(old.loc[name, c])} -> {_shown(row[c])}" for c in COLUMNS[1:]
                   if c in old.columns and _shown(old.loc[name, c]) != _shown(row[c])]
        added = [c for c in COLUMNS[1:] if c not in old.columns]
        print(f"{name}: {'; '.join(changes) or 'unchanged'}{'; new columns ' + ', '.join(added) if added else ''}")
        if not added:
            for problem in deviations(old.loc[name], row):
                print(f"    outside the test's tolerance: {problem}")
    GOLDEN.parent.mkdir(exist_ok=True)
    frame.to_csv(GOLDEN, index=False, float_format="%.9g")
    print(f"wrote {GOLDEN}")
    return 0


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))  # Ctrl-C, SIGTERM: no apm, no run folder left
