"""Text made from data for the terminal: every table of figures a command prints (summaries,
final figures, comparisons, greedy evaluations)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ics_lab.analysis.stats import ALPHA

if TYPE_CHECKING:
    from ics_lab.sweeps.compare import Comparison
    from ics_lab.mining.basic import BasicRule
    from ics_lab.mining.rules import RuleTable
    from ics_lab.populations.evaluate import SnapshotEvaluation
    from ics_lab.populations.rules import CompactionReport
    from ics_lab.runs.driver import Pacer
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


def snapshots_text(found: SnapshotEvaluation, metric: str) -> str:
    """Greedy evaluations of runs' snapshots (``evaluate_snapshots``): ``metric`` of each
    snapshot, a line per problem K and a column per run, with the mean over the runs; then,
    per run, as a share of the reference policy's: the last snapshot, the mean and the lowest
    of those evaluated (a collapse shows there)."""
    from pathlib import Path

    curves = found.curves
    names = [Path(c.run).name or c.run for c in curves]
    names = names if len(set(names)) == len(names) else [c.run for c in curves]
    problems = sorted({k for c in curves for k in c.problems})
    values = [{k: f[metric] for k, f in zip(c.problems, c.figures)} for c in curves]
    rows = []
    for k in problems:
        got = [v.get(k) for v in values]
        present = [g for g in got if g is not None]
        rows.append([str(k)] + ["" if g is None else f"{g:.3f}" for g in got] +
                    [f"{sum(present) / len(present):.3f}" if present else ""])
    reference = found.reference_figures[metric]
    options = ", ".join(f"{k}={v}" for k, v in sorted(found.task_options.items())) or "the task's defaults"
    head = (f"{metric} of greedy episodes of each snapshot ({found.episodes} episodes at seed {found.seed}; "
            f"{options}); {found.reference}: {reference:.3f}\n")
    lines = [head + table(rows, ["problem", *names, "mean"])]
    if reference:
        share = []
        for name, v in zip(names, values):
            low = min(v, key=v.get)
            share.append([name, f"{v[max(v)] / reference:.3f} (k={max(v)})",
                          f"{sum(v.values()) / len(v) / reference:.3f}", f"{v[low] / reference:.3f} (k={low})"])
        lines.append(f"as a share of {found.reference}'s {metric}:\n" +
                     table(share, ["run", "last snapshot", "mean", "lowest"]))
    return "\n\n".join(lines) + "\n"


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


def changes_text(rows: list[dict], lower_is_better: bool = False) -> str:
    """``compare --change``: per setting and teacher, the metric at both milestones and its move
    within the runs, with the interval (empty without rows)."""
    from tabulate import tabulate

    from ics_lab.analysis.summary import label

    if not rows:
        return ""
    first, last, metric = rows[0]["first"], rows[0]["last"], rows[0]["metric"]
    goal = "lower is better" if lower_is_better else "higher is better"
    lines = [f"{metric} within each run, k={last} minus k={first} ({goal}; run by run, then the mean over runs "
             "with its 95% bootstrap interval)"]
    for setting in dict.fromkeys(r["setting"] for r in rows):
        table = []
        for r in (r for r in rows if r["setting"] == setting):
            interval = "" if r["change_low"] != r["change_low"] else f" [{r['change_low']:+.3f}, {r['change_high']:+.3f}]"
            table.append([(setting + ": " if setting else "") + label(r["teacher"], r["group"]), str(r["runs"]),
                          f"{r['at_first']:.3f}", f"{r['at_last']:.3f}", f"{r['change']:+.3f}{interval}"])
        text = tabulate(table, ["teacher", "runs", f"k={first}", f"k={last}", "change"], tablefmt="plain",
                        disable_numparse=True, colalign=("left", "right", "right", "right", "right"))
        lines += ["  " + line for line in text.splitlines()]
    return "\n".join(lines) + "\n\n"


def compare_text(found: Comparison) -> str:
    """What ``ics-lab compare`` prints: the comparison, then the runs kept, computed and redone."""
    result = found.sweep
    redone = f", {result.redone} of them computed again: other code or input files" if result.redone else ""
    return comparison_text(found.summary, found.tests, found.metric, found.lower_is_better, found.count) + \
        changes_text(found.changes, found.lower_is_better) + (
        f"{len(result.jobs)} runs ({result.kept} kept from before, {result.computed} computed now in "
        f"{result.seconds:.1f} s{redone})\n")


def reproduce_text(found: Reproduction) -> str:
    """What ``ics-lab reproduce`` prints: the summary, then each teacher's final figures."""
    return summary_text(found.summary) + "\n" + final_text(found.final)


def compactions_text(reports: list[CompactionReport], what: str, metrics: tuple[str, ...]) -> str:
    """The compacted sets beside their full populations: rules kept, agreement, greedy figures."""
    from tabulate import tabulate

    figures = [m for m in metrics if reports and m in (reports[0].figures or {})]
    rows = []
    for r in reports:
        full = r.compacted.steps["rules"]
        rows.append([r.source, r.method, f"{len(r.compacted.table)}", f"{full}", f"{r.compacted.table.micro_size}",
                     f"{r.agreement:.3f}"]
                    + [f"{r.figures[m]:.3f} ({r.full_figures[m]:.3f})" for m in figures])
    head = ["source", "method", "rules kept", "of", "micro", "agreement"] + [f"{m} (full)" for m in figures]
    text = tabulate(rows, head, tablefmt="plain", disable_numparse=True,
                    colalign=("left", "left") + ("right",) * (len(head) - 2))
    return f"agreement: share of {what} where the compacted set's greedy answer is the full population's\n{text}"


def basic_rules_text(found: list[BasicRule], tables: list[RuleTable], limit: int | None = 20, full: bool = False) -> str:
    """The basic rules found in several runs, with their support (``limit`` at most, unless None)."""
    from ics_lab.mining import rules as rule_tables
    from ics_lab.mining.differences import short_condition_text
    from ics_lab.mining.rules import NamedRule

    first = tables[0]
    lines = [f"basic rules of {len(tables)} runs ({', '.join(t.source for t in tables)}): {len(found)}"]
    for b in found if limit is None else found[:limit]:
        rule = NamedRule(b.condition, b.action, b.prediction, 0.0, 1.0, b.numerosity, 0)
        care, value = rule.care_value()
        condition = (rule_tables.rule_line(first, rule).split(" -> ")[0] if full
                     else short_condition_text(care, value, first.bits))
        general = b.support - b.exact
        lines.append(f"  {condition} -> {first.actions[b.action]}  support {b.support}/{len(tables)} "
                     f"({b.exact} exact{f', {general} by a more general rule' if general else ''}), "
                     f"p={b.prediction:.0f}, n={b.numerosity}")
    if limit is not None and len(found) > limit:
        lines.append(f"  ... {len(found) - limit} more (--all shows every one)")
    return "\n".join(lines)


def rule_text(table: RuleTable, rule: Any, full: bool = False) -> str:
    """One rule a line, e.g. "ir_front<0.03, ir_right>=0.09 -> turn_left  p=812 e=3 F=0.91 n=12 exp=40 (ga)":
    the condition short (a sensor's levels and a camera object's bits as one term) or with
    ``full`` every specified bit."""
    from ics_lab.mining import rules as rule_tables
    from ics_lab.mining.differences import short_condition_text

    care, value = rule.care_value()
    if full:
        condition = rule_tables.rule_line(table, rule).split(" -> ")[0]
    else:
        condition = short_condition_text(care, value, table.bits)
    return (f"{condition} -> {table.actions[rule.action]}  p={rule.prediction:.0f} e={rule.error:.0f} "
            f"F={rule.fitness:.2f} n={rule.numerosity} exp={rule.experience} ({rule.origin})")


def rule_table_heading(table: RuleTable, label: str | None = None) -> str:
    """A table's first line: what it is (``label``: where it was read from), its rules, task and names."""
    where = f"task {table.task}" + (f", encoder {table.encoder}" if table.encoder else "")
    options = ", ".join(f"{k}={v}" for k, v in sorted(table.task_options.items()))
    name = table.source or "rules"
    if label is not None and label != table.source:
        name = f"{label}{f' (from {table.source})' if table.source else ''}"
    return (f"{name}: {len(table)} rules ({table.micro_size} micro) of {where}"
            f"{' (' + options + ')' if options else ''}; {len(table.bits)} bits, actions "
            f"{', '.join(table.actions)}")


def rules_text(table: RuleTable, limit: int | None = 20, full: bool = False, sort: str = "strength",
         label: str | None = None) -> str:
    """``ics-lab rules show``: the table's heading, then its rules a line each (``limit`` at most)."""
    from ics_lab.populations.rules import ordered

    rules = ordered(table, sort)
    shown = rules if limit is None else rules[:limit]
    lines = [rule_table_heading(table, label)] + [f"  {rule_text(table, r, full)}" for r in shown]
    if len(shown) < len(rules):
        lines.append(f"  ... {len(rules) - len(shown)} more (--all shows every rule)")
    return "\n".join(lines)


def pacer_text(pacer: Pacer) -> str:
    """A --realtime run's pace: its steps, how many were late and by how much."""
    if not pacer.steps:
        return f"real time x{pacer.factor:g}: no steps"
    return (f"real time x{pacer.factor:g}: {pacer.steps} steps, {pacer.late_steps} late; lag behind the "
            f"wall clock mean {1000 * pacer.lag_mean:.2f} ms, max {1000 * pacer.lag_max:.1f} ms")
