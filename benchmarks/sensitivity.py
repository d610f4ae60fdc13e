"""Benchmark: which paper cases change optimum when their start changes in the 12th digit.

Not a test: it measures. Each case (a shipped scenario) is solved from the library's initial
guess (the fly-in for a circle) and from that guess perturbed by 1e-12 relative
(``gekko_tow.optimisation.robust.perturbed``), each solve in its own ``nice -n 10`` process,
under each BLAS kernel choice asked for: ``default`` (OpenBLAS picks for this CPU) or a name
OpenBLAS accepts in OPENBLAS_CORETYPE (``Haswell``: the AVX2 kernels a CPU without AVX-512
gets). That variable is set in the worker processes only. A case *changes optimum* if its
Φ_tracking over the four solves (or however many) spreads by more than the robust mode's
AGREEMENT (0.1 %) of the smallest. The quality gate's retry is off, so what each start reaches
is what is reported; a failed solve shows its status (and Φ, if it converged). With
``--robust`` each case is solved by ``robust_solve`` instead, under each kernel, and its table
of starts printed; its first two starts are the two solves above (the same calls), so the
verdict is drawn from them and, apart, from the robust optima under the kernels.

    python benchmarks/sensitivity.py sec5b_wind10_free --kernels default,Haswell
    python benchmarks/sensitivity.py sec5b_wind10_free --kernels default,Haswell --robust
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import time

from workers import run_benchmark, worker_result  # benchmarks/workers.py, beside this script

PAPER_CASES = ("sec5a_wind0_free", "sec5a_wind5_free", "sec5a_wind10_free",
               "sec5b_wind5_free", "sec5b_wind10_free",
               "sec5c_towin_wind0", "sec5c_towin_wind5", "sec5c_towin_wind10")
STARTS = ("guess", "perturbed")
RELATIVE = 1e-12


def _cpu() -> float:
    own, apm = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + apm.ru_utime + apm.ru_stime


def solve_one(name: str, start: str) -> dict:
    """One solve of scenario ``name`` from the library's guess or its perturbation, in this process."""
    import gekko_tow as gt
    from gekko_tow.optimisation.robust import perturbed

    scenario = gt.load_scenario(name)
    began = time.perf_counter()
    guess = gt.initial_guess(scenario.problem)
    if start == "perturbed":
        guess = perturbed(guess, RELATIVE)
    try:
        result, status = gt.solve_trajectory(scenario.problem, scenario.tuning, guess=guess, retry=False), "ok"
    except gt.SolveError as err:
        result, status = getattr(err, "result", None), str(err).split(":")[0]
    return {"case": name, "start": start, "status": status,
            "tracking_m2s": None if result is None else result.objective_parts["tracking"],
            "presolve_it": None if result is None else result.presolve.iterations,
            "opt_it": None if result is None else result.report.iterations,
            "wall_s": time.perf_counter() - began, "cpu_s": _cpu()}


def solve_robust(name: str) -> dict:
    """``robust_solve`` of scenario ``name`` in this process: its best Φ and table of starts."""
    import gekko_tow as gt
    from gekko_tow.optimisation.robust import robust_solve

    scenario = gt.load_scenario(name)
    began = time.perf_counter()
    try:
        solved = robust_solve(scenario.problem, scenario.tuning)
    except gt.SolveError as err:
        return {"case": name, "status": str(err), "wall_s": time.perf_counter() - began, "cpu_s": _cpu()}
    return {"case": name, "status": "ok", "tracking_m2s": solved.result.objective_parts["tracking"],
            "describe": solved.describe(), "starts": solved.starts.to_dict(orient="records"),
            "wall_s": time.perf_counter() - began, "cpu_s": _cpu()}


def run_isolated(kernel: str, *worker: str) -> dict:
    """A worker (``--worker`` arguments) in a fresh ``nice -n 10`` process under ``kernel``."""
    env = dict(os.environ)
    env.pop("OPENBLAS_CORETYPE", None)
    if kernel != "default":
        env["OPENBLAS_CORETYPE"] = kernel
    result, why = worker_result(["nice", "-n", "10", sys.executable, __file__, "--worker", *worker], env)
    return result if result is not None else {"case": worker[0], "status": f"worker failed: {why}"}


def _phi(row: dict) -> str:
    return "—" if row.get("tracking_m2s") is None else f"{row['tracking_m2s']:.6g}"


def _verdict(verdict: bool | None) -> str:
    return "CHANGES OPTIMUM" if verdict else "same optimum" if verdict is not None else "undecided"


def changed(rows: list[dict], agreement: float) -> bool | None:
    """Whether the solves of one case spread by more than ``agreement`` of the smallest Φ (None:
    fewer than two converged)."""
    values = [r["tracking_m2s"] for r in rows if r.get("tracking_m2s") is not None]
    values = [v for v in values if v == v]  # a failed robust start's Φ is NaN
    if len(values) < 2:
        return None
    return max(values) - min(values) > agreement * min(values)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", default=PAPER_CASES)
    parser.add_argument("--kernels", default="default,Haswell",
                        help="comma-separated: default and/or OPENBLAS_CORETYPE names (default: default,Haswell)")
    parser.add_argument("--robust", action="store_true", help="robust_solve each case instead")
    parser.add_argument("--worker", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        row = solve_robust(args.worker[0]) if args.worker[1:] == ["robust"] else solve_one(*args.worker)
        print("RESULT " + json.dumps(row), flush=True)
        return 0
    from gekko_tow.optimisation.robust import AGREEMENT

    kernels = [k.strip() for k in args.kernels.split(",") if k.strip()]
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()}, "
          f"Python {platform.python_version()}, load average {os.getloadavg()[0]:.1f}; kernels {kernels}")
    verdicts = []
    for name in args.scenarios:
        rows = []
        for kernel in kernels:
            for start in (["robust"] if args.robust else STARTS):
                row = {"kernel": kernel, **run_isolated(kernel, name, start)}
                rows.append(row)
                its = f"{row['presolve_it']}+{row['opt_it']}" if row.get("opt_it") is not None else "—"
                print(f"{name:<21}{kernel:<9}{start:<10} Φ_track {_phi(row):>12} m²s  it {its:>7}  "
                      f"{row['status']:<20} wall {row.get('wall_s', float('nan')):6.0f} s  "
                      f"cpu {row.get('cpu_s', float('nan')):6.0f} s  load {os.getloadavg()[0]:.1f}", flush=True)
                for s in row.get("starts", []):
                    print(f"    {s['start']:<40} {s['status']:<20} Φ_track {s['tracking_m2s']:.6g} m²s  "
                          f"at best: {s['at_best']}", flush=True)
                if row.get("describe"):
                    print(f"    {row['describe']}", flush=True)
        plain = [s for r in rows for s in r.get("starts", [])[:2]] if args.robust else rows
        verdict = changed(plain, AGREEMENT)
        verdicts.append(verdict)
        print(f"{name}: {_verdict(verdict)} from the guess and its perturbation under {', '.join(kernels)} "
              f"(Φ_track {', '.join(_phi(r) for r in plain)} m²s; agreement {AGREEMENT:.1%})", flush=True)
        if args.robust:
            print(f"{name}: robust optimum {_verdict(changed(rows, AGREEMENT))} under {', '.join(kernels)} "
                  f"(Φ_track {', '.join(_phi(r) for r in rows)} m²s)", flush=True)
    return 1 if any(verdicts) else 0



if __name__ == "__main__":
    run_benchmark(main, "sensitivity.py")
