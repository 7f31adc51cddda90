"""Text made from data for the terminal: every table of figures a command prints (summaries,
final figures, comparisons, greedy evaluations)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ics_lab.analysis.stats import ALPHA

if TYPE_CHECKING:
    from ics_lab.sweeps.compare import Comparison
    from ics_lab.sweeps.paper import Reproduction


def table(rows: list[list[str]], headers: list[str]) -> str:
    """A text table: the first column to the left, the figures to the right (tabulate)."""
    from tabulate import tabulate

    return tabulate(rows, headers, tablefmt="plain", disable_numparse=True,
                    colalign=("left",) + ("right",) * (len(headers) - 1))


def evaluation_text(results: dict[str, dict[str, dict[str, float]]], episodes: int, title: str = "") -> str:
    """Greedy evaluations (``ics_lab.populations.evaluate.evaluations``) as a table: a line per
    policy (and robot, where the task has several), a column per metric."""
    several = len(next(iter(results.values()))) > 1
    rows = {f"{policy} {robot}" if several else policy: figures
            for policy, per_robot in results.items() for robot, figures in per_robot.items()}
    names = list(next(iter(rows.values())))
    head = f"{title} ({episodes} episodes each)\n" if title else ""
    return head + table([[label] + [f"{figures[k]:.3f}" for k in names] for label, figures in rows.items()],
                        ["policy", *names]) + "\n"


INTERVAL_NAMES = {"t": "Student-t", "bootstrap": "bootstrap"}


def summary_text(rows: list[dict], interval: str = "t", digits: int = 2, goal: str = "",
                   effort: bool = False, count: str = "exploit") -> str:
    """The summary as text: per setting and metric, a line per teacher (and group) with
    milestones across; ``goal`` ("lower is better") heads each metric, and ``effort`` adds
    the teaching effort used up to the last milestone."""
    from tabulate import tabulate

    from ics_lab.analysis.summary import WINDOW, label

    milestones = sorted({r["problem"] for r in rows})
    lines = []
    for setting in dict.fromkeys(r["setting"] for r in rows):
        for metric in dict.fromkeys(r["metric"] for r in rows if r["setting"] == setting):
            fmt = f"{{:.{max(digits, 4) if metric == 'system_error' else digits}f}}"
            if count == "steps":
                over = (f"the last {WINDOW} exploit problems run before learning step k, or all where fewer have "
                        "run (learning steps: explore steps, taught ones included)")
            else:
                problems = "exploit problems" if count == "exploit" else "problems, explore and exploit,"
                over = f"{problems} k-{WINDOW - 1}..k, 1..k for k < {WINDOW}"
            head = (f"{setting + ': ' if setting else ''}{metric} ({goal + '; ' if goal else ''}at k: the mean over "
                    f"{over}; 95% {INTERVAL_NAMES[interval]} interval over runs")
            head += (f"; teaching effort and learning steps (explore steps, taught ones included): the mean "
                     f"used up to k={max(milestones)})") if effort else ")"
            lines.append(head)
            table = []
            chosen = [r for r in rows if (r["setting"], r["metric"]) == (setting, metric)]
            for group, teacher in dict.fromkeys((r["group"], r["teacher"]) for r in chosen):
                cells = {r["problem"]: r for r in chosen if (r["group"], r["teacher"]) == (group, teacher)}
                last = cells[max(cells)]
                line = [label(teacher, group), last["runs"]] + [_cell(cells.get(k), fmt) for k in milestones]
                if effort:
                    line += [f"{last['teachings']:.1f}", f"{last['taught_steps']:.1f}",
                             f"{last['learning_steps']:.0f}"]
                table.append(line)
            headers = ["teacher", "runs"] + [f"k={k}" for k in milestones] + \
                (["teachings", "taught steps", "learning steps"] if effort else [])
            text = tabulate(table, headers, tablefmt="plain", disable_numparse=True,
                            colalign=("left",) + ("right",) * (len(headers) - 1))
            lines += ["  " + line for line in text.splitlines()]
            lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _cell(row: dict | None, fmt: str) -> str:
    if row is None:
        return ""
    if row["ci_low"] != row["ci_low"]:  # one run: no interval
        return fmt.format(row["mean"])
    return f"{fmt.format(row['mean'])} [{fmt.format(row['ci_low'])}, {fmt.format(row['ci_high'])}]"


def final_text(figures: list[dict]) -> str:
    """Each teacher's final figures (``ics_lab.analysis.summary.final_figures``), a line each."""
    width = max([16] + [len(row["teacher"]) + 2 for row in figures])
    return "".join(f"  {row['teacher']:<{width}}{row['metric']} over the last {row['problems']} exploit problems, "
                   f"per run: mean {row['mean']:.3f}, min {row['min']:.3f}, max {row['max']:.3f} ({row['runs']} runs)\n"
                   for row in figures)


def comparison_text(summary: list[dict], tests: list[dict], metric: str, lower_is_better: bool,
                      count: str = "exploit") -> str:
    """The summary of the main metric with its teaching effort, then per setting the
    pairwise tests and their verdicts."""
    from tabulate import tabulate

    rows = [r for r in summary if r["metric"] == metric]
    milestones = sorted({r["problem"] for r in rows})
    goal = "lower is better" if lower_is_better else "higher is better"
    lines = []
    for setting in dict.fromkeys(r["setting"] for r in rows):
        lines += summary_text([r for r in rows if r["setting"] == setting], interval="bootstrap", digits=3,
                                goal=goal, effort=True, count=count).rstrip("\n").splitlines()
        pairs = [t for t in tests if t["setting"] == setting]
        if pairs:
            several = any(t["group"] for t in pairs)
            lines.append("  Mann-Whitney U tests (two-sided; p Holm-adjusted over the pairs"
                         f"{' of one robot' if several else ''}; A = P(a > b); * p < {ALPHA}):")

            def name(t: dict) -> str:
                return f"{t['group'] + ': ' if t['group'] else ''}{t['teacher_a']} vs {t['teacher_b']}"

            for cell in (_test_cell, _difference_cell, _ratio_cell):
                if cell is _difference_cell:
                    lines.append("  difference of the means, a - b, with its 95% bootstrap interval (each "
                                 "teacher's runs resampled on their own):")
                if cell is _ratio_cell:
                    if all(t["ratio"] != t["ratio"] for t in pairs):  # a metric that can be negative
                        continue
                    lines.append("  ratio of the means, a / b, with its 95% bootstrap interval:")
                table = []
                for pair in dict.fromkeys(name(t) for t in pairs):
                    cells = {t["problem"]: t for t in pairs if name(t) == pair}
                    table.append([pair] + [cell(cells.get(k)) for k in milestones])
                text = tabulate(table, [""] + [f"k={k}" for k in milestones], tablefmt="plain", disable_numparse=True,
                                colalign=("left",) + ("right",) * len(milestones))
                lines += ["  " + line for line in text.splitlines()]
            verdicts: dict[tuple, list[str]] = {}
            for t in pairs:
                if t["better"]:
                    other = t["teacher_b"] if t["better"] == t["teacher_a"] else t["teacher_a"]
                    verdicts.setdefault((t["group"], t["better"], other), []).append(str(t["problem"]))
            for (group, better, other), ks in verdicts.items():
                lines.append(f"  {group + ': ' if group else ''}{better} is better than {other} at k={', '.join(ks)}")
            if not verdicts:
                lines.append("  no significant difference between teachers")
        lines.append("")
    return "\n".join(lines)


def _difference_cell(row: dict | None) -> str:
    if row is None or row["difference"] != row["difference"]:
        return ""
    if row["diff_low"] != row["diff_low"]:
        return f"{row['difference']:+.3f}"
    return f"{row['difference']:+.3f} [{row['diff_low']:+.3f}, {row['diff_high']:+.3f}]"


def _ratio_cell(row: dict | None) -> str:
    if row is None or row["ratio"] != row["ratio"]:
        return ""
    if row["ratio_low"] != row["ratio_low"]:
        return f"{row['ratio']:.3f}"
    return f"{row['ratio']:.3f} [{row['ratio_low']:.3f}, {row['ratio_high']:.3f}]"


def _test_cell(row: dict | None) -> str:
    if row is None or row["p_holm"] != row["p_holm"]:
        return ""
    return f"p={row['p_holm']:.2g}{'*' if row['p_holm'] < ALPHA else ' '} A={row['prob_a_greater']:.2f}"


def compare_text(found: Comparison) -> str:
    """What ``ics-lab compare`` prints: the comparison, then the runs kept, computed and redone."""
    result = found.sweep
    redone = f", {result.redone} of them computed again: other code or input files" if result.redone else ""
    return comparison_text(found.summary, found.tests, found.metric, found.lower_is_better, found.count) + (
        f"{len(result.jobs)} runs ({result.kept} kept from before, {result.computed} computed now in "
        f"{result.seconds:.1f} s{redone})\n")


def reproduce_text(found: Reproduction) -> str:
    """What ``ics-lab reproduce`` prints: the summary, then each teacher's final figures."""
    return summary_text(found.summary) + "\n" + final_text(found.final)
