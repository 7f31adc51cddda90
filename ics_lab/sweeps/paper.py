"""The paper's Woods2 experiment (its Table 1): teaching against no teaching, over seeds.

5000 problems, 10 experiments, N=800, 50 teachings, chi=0.8, mu=0.04 (the other
parameters are Wilson's Woods2 ones, the task's defaults). Writes into the
output folder (a sweep's, see ``ics_lab.store.folders``): ``runs/<name>/`` for
every run (its own table and population),
``results.parquet``/``.csv`` (all runs), ``summary.parquet``/``.csv``,
``steps.png`` (the paper's Fig. 6) and ``system_error.png`` (Fig. 7).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TextIO

from ics_lab.errors import ConfigError
from ics_lab.sweeps.compare import collect
from ics_lab.analysis.plots import plot_curves
from ics_lab.store.results import to_arrow, write_table
from ics_lab.runs.run import RunSpec
from ics_lab.analysis.summary import final_figures, milestones_for, summarize
from ics_lab.sweeps.sweep import Sweep, execute_sweep

TABLE1_XCS = {"N": 800, "chi": 0.8, "mu": 0.04}  # Table 1's learner parameters
WOODS2_OPTIMUM = 1.6875


@dataclass(frozen=True)
class Reproduction:
    """The experiment's summary rows (summary.csv) and each teacher's final figures (the last
    1000 exploit problems' steps, per run)."""

    summary: list[dict]
    final: list[dict]


def reproduce(out: Path, *, teachers: tuple[str, ...] | list[str] = ("none", "oracle"), seeds: int = 10,
              problems: int = 5000, workers: int | None = None, base: RunSpec | None = None,
              overwrite: bool = False, quiet: bool = False, stream: TextIO | None = None) -> Reproduction:
    """Run the experiment as a sweep (resumable: the same ``out`` keeps finished runs); returns
    its summary rows and final figures (``ics_lab.cli.report`` makes the text the command prints)."""
    base = base or RunSpec("woods2")
    if base.task != "woods2":
        raise ConfigError(f"reproduce {base.task!r}: the paper's experiment is on woods2")
    base = replace(base, xcs={**TABLE1_XCS, **base.xcs}, problems=problems)
    sweep = Sweep(base, tuple(teachers), seeds)
    out = Path(out)
    rows: list[dict] = []
    final: list[dict] = []

    def write(result: object) -> None:  # while the sweep still holds the folder
        table = collect(out, sweep)
        rows.extend(summarize(table, milestones=milestones_for(problems)))
        write_table(to_arrow({k: [r[k] for r in rows] for k in rows[0]}), out / "summary")
        plot_curves(table, "steps", out / "steps.png", "Woods2", ylabel="steps to food", optimum=WOODS2_OPTIMUM,
                    early=500)
        plot_curves(table, "system_error", out / "system_error.png", "Woods2", ylabel="system error", early=500)
        write_table(table, out / "results")  # last: results.parquet marks a complete experiment
        final.extend(final_figures(table))

    execute_sweep(sweep, out, workers=workers, force=overwrite, quiet=quiet, stream=stream, then=write)
    return Reproduction(rows, final)
