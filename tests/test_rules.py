"""Rules as knowledge: classifier records, rule tables in every format, compaction (known answers,
and Woods2 in full), basic rules across runs, and runs that start from rules (recycling), with
the one-line errors of bad, foreign and misfitting files."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from ics_lab import cli
from ics_lab.errors import ConfigError, FileFormatError, InputError
from ics_lab.runs.run import RunSpec, build, run
from ics_lab.store.populations import load_population
from ics_lab.mining import rules as rule_tables
from ics_lab.mining.agreement import greedy_actions
from ics_lab.mining.basic import basic_rules
from ics_lab.mining.compaction import agreement, cra, quick_filter
from ics_lab.mining.recycling import map_rules
from ics_lab.mining.rules import NamedRule, RuleTable
from ics_lab.plugins import load_task, parse_teacher
from ics_lab.xcs import XCS, ClassifierRecord, XCSConfig

from test_bad_input import fails

BITS, ACTIONS = ("front", "left"), ("forward", "turn")


def rule(condition: str, action: int, prediction: float = 1000.0, fitness: float = 1.0, numerosity: int = 1,
         experience: int = 50, error: float = 0.0) -> NamedRule:
    return NamedRule(condition, action, prediction, error, fitness, numerosity, experience, 1.0, 0, "ga")


def table(*rules: NamedRule, bits: tuple[str, ...] = BITS, actions: tuple[str, ...] = ACTIONS,
          source: str = "hand") -> RuleTable:
    return RuleTable("woods2", bits, actions, tuple(rules), source=source)


ALL_TWO_BITS = [np.array([a, b], dtype=np.uint8) for a in (0, 1) for b in (0, 1)]


# -- classifier records -------------------------------------------------------------------

def test_records_are_inserted_as_given_and_a_bad_one_changes_nothing():
    xcs = XCS(XCSConfig(N=20), n_actions=2, n_bits=3, seed=0)
    state = xcs.rng.bit_generator.state
    slots = xcs.insert_records([ClassifierRecord("1#0", 1, 500.0, 2.0, 0.5, numerosity=3, experience=7),
                                ClassifierRecord("###", 0)])
    assert xcs.rng.bit_generator.state == state  # no random number drawn
    cols = xcs.population.columns()
    assert list(cols["condition"]) == ["1#0", "###"] and list(cols["numerosity"]) == [3, 1]
    assert cols["prediction"][1] == xcs.config.p_I and cols["fitness"][1] == xcs.config.F_I
    assert list(cols["origin"]) == ["inserted", "inserted"] and xcs.pop.micro_size == 4
    assert xcs.pop.prediction[slots[0]] == 500.0 and xcs.pop.experience[slots[0]] == 7
    before = xcs.population.columns()
    bad = [
        ([ClassifierRecord("1#", 0)], "record 0: condition of length 2"),
        ([ClassifierRecord("1x0", 0)], "record 0: condition '1x0'"),
        ([ClassifierRecord("000", 2)], "record 0: action 2 is out of range"),
        ([ClassifierRecord("000", 0), ClassifierRecord("001", 0, fitness=0.0)], "record 1: fitness 0.0"),
        ([ClassifierRecord("000", 0, error=float("nan"))], "record 0: error nan"),
        ([ClassifierRecord("000", 0), ClassifierRecord("000", 0)], "records 0 and 1 have the same condition"),
        ([ClassifierRecord("1#0", 1)], "already holds condition '1#0'"),
        ([ClassifierRecord("000", 0, numerosity=17)], "more than N=20"),
        ([ClassifierRecord("000", 0, origin="magic")], "origin 'magic' is unknown"),
    ]
    for records, message in bad:
        with pytest.raises(InputError, match=message.replace("(", r"\(")):
            xcs.insert_records(records)
        after = xcs.population.columns()
        assert all(np.array_equal(before[k], after[k]) for k in before)


def test_inserted_rules_are_stamped_with_the_learners_time():
    xcs = XCS(XCSConfig(N=20), n_actions=2, n_bits=2, seed=0)
    xcs.time = 40
    xcs.insert_records([ClassifierRecord("1#", 0, time_stamp=5)])
    xcs.insert_records([ClassifierRecord("0#", 0, time_stamp=5)], keep_time_stamps=True)
    assert sorted(xcs.population.columns()["time_stamp"].tolist()) == [5, 40]


# -- rule tables --------------------------------------------------------------------------

CONVERGED = Path(__file__).parent / "data" / "woods2_converged"
CONVERGED_SPEC = RunSpec("woods2", seed=0, problems=2000)


@pytest.fixture(scope="module")
def woods2_run(tmp_path_factory) -> Path:
    """A converged Woods2 run (no teacher, 2000 problems): a copy of the one stored in
    tests/data/woods2_converged (its population, run.json and results), which
    test_the_stored_converged_run_is_the_one_the_code_gives holds to the code."""
    out = tmp_path_factory.mktemp("woods2") / "run"
    shutil.copytree(CONVERGED, out)
    return out


@pytest.mark.slow  # 2000 Woods2 problems
def test_the_stored_converged_run_is_the_one_the_code_gives(tmp_path):
    """The run the rule-table tests read is what the code computes now. To take it again:
    ics-lab run woods2 --seed 0 --problems 2000 --out tests/data/woods2_converged, then
    remove results.csv."""
    import pyarrow.parquet as pq

    run(CONVERGED_SPEC, tmp_path / "run")
    stored, now = load_population(CONVERGED), load_population(tmp_path / "run")
    a, b = stored.population.columns(), now.population.columns()
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    assert pq.read_table(CONVERGED / "results.parquet").equals(pq.read_table(tmp_path / "run" / "results.parquet"))
    assert json.loads((CONVERGED / "run.json").read_text())["spec"] == CONVERGED_SPEC.to_dict()


def test_every_format_reads_back_to_the_same_table(tmp_path, woods2_run):
    from ics_lab.store.populations import load_rules

    learned = load_rules(woods2_run)
    assert learned.task == "woods2" and len(learned.bits) == 24 and learned.actions[0] == "N"
    hand = RuleTable("wall_follow", ("ir_front<0.03", "ball.seen"), ("forward", "veer_left"),
                     (rule("1#", 1, 812.25, 0.91, 12), rule("##", 0, 1e-300, 1e-17, 1, 0, 3.0),
                      rule("01", 0, -5.5, 0.3333333333333333, 2)), encoder="ir",
                     task_options={"arena": "square", "episode_steps": 60}, covering="similar", source="hand")
    for source in (learned, hand):
        for fmt in ("parquet", "csv", "text"):
            path = tmp_path / f"rules.{fmt}"
            assert rule_tables.write(source, path, fmt) == fmt
            assert rule_tables.read(path) == source, fmt
    text = rule_tables.to_text(hand).splitlines()
    assert text[1] == ("ir_front<0.03 -> veer_left  p=812.25 e=0 F=0.91 n=12 exp=50 as=1 t=0 origin=ga")
    assert text[2].startswith("any input -> forward  p=1e-300 e=3 F=1e-17")
    assert text[3].startswith("not ir_front<0.03 and ball.seen -> forward")
    csv = (tmp_path / "rules.csv").read_text().splitlines()
    assert csv[0].startswith("# ics-lab-rules {") and csv[1].startswith("condition,tests,action,")
    assert "ir_front<0.03=0 ball.seen=1" in csv[4]
    # a table's learner holds exactly its rules
    again = rule_tables.from_learner(learned.learner(), learned.bits, learned.actions, "woods2")
    assert again.rules == learned.rules


def test_the_population_and_its_table_act_alike(woods2_run):
    from ics_lab.store.populations import load_rules

    population = load_population(woods2_run)
    learner = load_rules(woods2_run).learner()
    states = load_task("woods2")(np.random.default_rng(0)).states()
    assert agreement(population, learner, states) == 1.0


def test_a_policy_is_read_once_and_a_rule_set_evaluates_as_its_file(tmp_path, woods2_run):
    """read_policy names what a text stands for; a table's rules evaluate the same whether given
    as a RuleSet or as the file they were written to (no file is needed to pass them)."""
    from ics_lab.populations.evaluate import evaluate
    from ics_lab.populations.policies import (RandomActions, RuleSet, SavedPopulation, TeacherAdvice,
                                              read_policy)
    from ics_lab.store.populations import load_rules

    table = load_rules(woods2_run)
    path = tmp_path / "rules.csv"
    rule_tables.write(table, path, "csv")
    assert read_policy("random") == RandomActions()
    assert read_policy(str(woods2_run)) == SavedPopulation(str(woods2_run))
    assert isinstance(read_policy(str(path)), RuleSet) and read_policy(str(path)).label == str(path)
    assert read_policy("oracle") == TeacherAdvice(parse_teacher("oracle")) and read_policy("oracle").label == "oracle"
    spec = RunSpec("woods2")
    from_file = evaluate(spec, str(path), episodes=3)
    assert evaluate(spec, RuleSet(table), episodes=3) == from_file


@pytest.mark.parametrize("content, message", [
    (b"random bytes \x00\xff", "not a rule table"),
    (b"# ics-lab-rules {not json\n", "the header line is not valid JSON"),
    (b'# ics-lab-rules {"format": "ics-lab-rules", "version": 9}\n', "format version 9"),
    (b'# ics-lab-rules {"format": "something-else"}\n', "not an ics-lab rule table"),
    (b'# ics-lab-rules {"format": "ics-lab-rules", "version": 1, "task": "woods2", "bits": ["a", "b"], '
     b'"actions": ["x"]}\nnot a and c -> x  p=1 e=0 F=1 n=1\n', "line 2: 'c' is not one of the header's bits"),
    (b'# ics-lab-rules {"format": "ics-lab-rules", "version": 1, "task": "woods2", "bits": ["a", "b"], '
     b'"actions": ["x"]}\na -> y  p=1 e=0 F=1 n=1\n', "line 2: action 'y' is not one of"),
    (b'# ics-lab-rules {"format": "ics-lab-rules", "version": 1, "task": "woods2", "bits": ["a", "b"], '
     b'"actions": ["x"]}\na -> x  p=1 e=0 n=1\n', "line 2: no F="),
    (b'# ics-lab-rules {"format": "ics-lab-rules", "version": 1, "task": "woods2", "bits": ["a", "a"], '
     b'"actions": ["x"]}\n', "names bit 'a' twice"),
    (b'# ics-lab-rules {"format": "ics-lab-rules", "version": 1, "task": "woods2", "bits": ["a", "b"], '
     b'"actions": ["x"]}\ncondition,tests,action,prediction,error,fitness,numerosity,experience,action_set_size,'
     b'time_stamp,origin\n1#,a=0,x,1,0,1,1,0,1,0,ga\n', "row 1: its tests 'a=0' disagree with its condition"),
    (b'# ics-lab-rules {"format": "ics-lab-rules", "version": 1, "task": "woods2", "bits": ["a", "b"], '
     b'"actions": ["x"]}\ncondition,tests,action,prediction,error,fitness,numerosity,experience,action_set_size,'
     b'time_stamp,origin\n1#,a=1,x,1,0,0,1,0,1,0,ga\n', "row 1: a parameter is out of range"),
    (b'# ics-lab-rules {"format": "ics-lab-rules", "version": 1, "task": "woods2", "bits": ["a", "b"], '
     b'"actions": ["x"]}\ncondition,action\n1#,x\n', "no column 'prediction'"),
])
def test_a_bad_rule_file_is_an_error_naming_it(tmp_path, content, message):
    path = tmp_path / "rules.txt"
    path.write_bytes(content)
    with pytest.raises(FileFormatError, match=message.replace("(", r"\(")) as caught:
        rule_tables.read(path)
    assert str(caught.value).startswith(str(path))


def test_a_results_table_or_a_population_is_not_a_rule_table(tmp_path, woods2_run):
    with pytest.raises(FileFormatError, match="without a rule table's header"):
        rule_tables.read(woods2_run / "results.parquet")
    with pytest.raises(FileFormatError, match="a population archive"):
        rule_tables.read(woods2_run / "population.npz")


# -- compaction ---------------------------------------------------------------------------

def test_cra_and_the_filter_on_a_hand_made_population_give_the_known_sets():
    r1 = rule("0#", 0, 1000.0, 1.0, 5, 90)  # the two rules that say it all
    r2 = rule("1#", 1, 1000.0, 1.0, 5, 80)
    r3 = rule("00", 0, 900.0, 0.5, 1, 3)  # agrees with r1 where it matches: not needed
    r4 = rule("##", 1, 100.0, 0.2, 1, 60, error=400.0)  # loses everywhere it competes: not needed
    r5 = rule("11", 0, 10.0, 0.1, 1, 60)  # loses to r2
    full = table(r1, r2, r3, r4, r5)
    learner = full.learner()
    answers = [greedy_actions(learner, s) for s in ALL_TWO_BITS]
    assert answers == [{0}, {0}, {1}, {1}]
    done = cra(full, ALL_TWO_BITS)
    assert done.table.rules == (r1, r2) and done.agreement == 1.0
    assert done.steps == {"rules": 5, "first_n": 2, "step_3": 2, "final": 2}
    assert quick_filter(full, ALL_TWO_BITS, 10, 10.0).table.rules == (r1, r2)
    # a rule needed at state 11 but inexperienced: the filter drops it, CRA keeps it
    lone = rule("11", 1, 1000.0, 1.0, 1, 2)
    r2_left = rule("10", 1, 1000.0, 1.0, 5, 80)
    partial = table(r1, r2_left, lone)
    assert cra(partial, ALL_TWO_BITS).table.rules == (r1, r2_left, lone)
    filtered = quick_filter(partial, ALL_TWO_BITS, 10, 10.0)
    assert filtered.table.rules == (r1, r2_left) and filtered.agreement == 0.75
    assert agreement(partial.learner(), filtered.table.learner(), ALL_TWO_BITS) == 0.75


def test_cra_step_3_drops_rules_that_added_nothing():
    # ordered by numerosity: r_a (covers 0#), r_b (adds nothing: 00 already answered a0), r_c (1#)
    r_a = rule("0#", 0, 1000.0, 1.0, 9)
    r_b = rule("00", 0, 1000.0, 1.0, 8)
    r_c = rule("1#", 1, 1000.0, 1.0, 7)
    done = cra(table(r_a, r_b, r_c), ALL_TWO_BITS)
    assert done.steps["first_n"] == 3 and done.steps["step_3"] == 2 and done.table.rules == (r_a, r_c)


def test_cra_agrees_on_every_woods2_state_and_its_set_walks_optimally(woods2_run):
    from ics_lab.store.populations import load_rules

    full = load_rules(woods2_run)
    task = load_task("woods2")(np.random.default_rng(0))
    states = task.states()
    done = cra(full, states)
    assert len(done.table) < len(full) // 10
    population = load_population(woods2_run)
    compacted = done.table.learner()
    assert agreement(population, compacted, states) == 1.0
    # where the full population moves optimally, so does the compacted set: every cell
    for cell, bits in zip(task.blanks, states):
        assert greedy_actions(compacted, bits) <= set(task.best_actions(cell)), cell
    assert cra(full, states) == done  # deterministic


def test_rules_compact_command_prints_the_comparison_and_writes_the_set(capsys, tmp_path, woods2_run):
    out = tmp_path / "cra.txt"
    assert cli.main(["rules", "compact", str(woods2_run), "--method", "cra", "--evaluation-episodes", "20",
                     "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "every state woods2 lists (288, of which 70 distinct)" in text
    row = next(line for line in text.splitlines() if line.startswith(str(woods2_run)))
    assert row.split()[1:3] == ["cra", str(len(rule_tables.read(out)))] and "1.000" in row
    assert cli.main(["rules", "compact", str(woods2_run), "--evaluation-episodes", "0"]) == 0
    text = capsys.readouterr().out
    assert " cra " in text and " filter " in text


# -- basic rules --------------------------------------------------------------------------

def test_basic_rules_are_found_with_their_support():
    a = rule("0#", 0)
    runs = [table(a, rule("11", 1), source="r1"), table(a, rule("10", 1), source="r2"),
            table(rule("##", 0, numerosity=4), rule("1#", 1), source="r3")]
    found = basic_rules(runs, min_support=2)
    by_rule = {(b.condition, b.action): b for b in found}
    # "0#" -> 0: held exactly by r1 and r2, and by r3's more general "##"
    assert by_rule[("0#", 0)].support == 3 and by_rule[("0#", 0)].exact == 2 and by_rule[("0#", 0)].runs == (0, 1, 2)
    # "11" -> 1 (r1) and "10" -> 1 (r2) are each supported by r3's "1#"; "1#" by r3 alone
    assert by_rule[("11", 1)].support == 2 and by_rule[("10", 1)].support == 2 and ("1#", 1) not in by_rule
    # "00" -> 0 is not a rule of any run; "##" -> 0 is r3's alone
    assert ("##", 0) not in by_rule and found[0].condition == "0#"
    assert basic_rules(runs, min_support=3) == [by_rule[("0#", 0)]]


def test_rules_basic_and_show_commands(capsys, tmp_path, woods2_run):
    other = tmp_path / "other"
    run(RunSpec("woods2", seed=1, problems=300), other)
    assert cli.main(["rules", "basic", str(woods2_run), str(other), "--limit", "3"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("basic rules of 2 runs") and "support 2/2" in text
    assert cli.main(["rules", "show", str(woods2_run), "--limit", "2", "--full"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"{woods2_run}: ") and "task woods2" in lines[0] and len(lines) == 4


# -- recycling ----------------------------------------------------------------------------

WALL = load_task("wall_follow")


def wall_table(*rules: NamedRule, encoder: str = "ir") -> RuleTable:
    task = WALL(np.random.default_rng(0), encoder=encoder)
    robot = task.robots[0]
    task.close()
    return RuleTable("wall_follow", robot.bit_names, robot.action_names, tuple(rules), encoder=encoder)


def test_rules_map_by_name_into_another_encoder_and_refuse_bits_it_lacks():
    ir = wall_table(rule("1" + "#" * 23, 0))
    camera = WALL(np.random.default_rng(0), encoder="ir+camera")
    target = camera.robots[0]
    camera.close()
    assert len(target.bit_names) > len(ir.bits)
    (mapped,) = map_rules(ir, target.bit_names, target.action_names)
    assert mapped.condition[target.bit_names.index(ir.bits[0])] == "1" and mapped.specificity == 1
    wide = RuleTable("wall_follow", target.bit_names, target.action_names,
                     (rule("#" * (len(target.bit_names) - 1) + "1", 0),))
    with pytest.raises(ConfigError, match=f"1 bit that rules test \\({target.bit_names[-1]}"):
        map_rules(wide, ir.bits, ir.actions, "robot0")
    with pytest.raises(ConfigError, match="rules of other bits: none of the table's 2 bits"):
        map_rules(table(rule("1#", 0)), ir.bits, ir.actions)


@pytest.fixture(scope="module")
def converged_rules(tmp_path_factory, woods2_run) -> Path:
    from ics_lab.store.populations import load_rules

    path = tmp_path_factory.mktemp("rules") / "woods2.parquet"
    full = load_rules(woods2_run)
    rule_tables.write(cra(full, load_task("woods2")(np.random.default_rng(0)).states()).table, path)
    return path


def test_a_run_started_from_rules_holds_them_and_acts_as_they_say(tmp_path, converged_rules):
    loaded = rule_tables.read(converged_rules)
    spec = RunSpec("woods2", seed=3, problems=5, init_rules=str(converged_rules))
    task, sessions, _ = build(spec)
    cols = sessions[0].xcs.population.columns()
    task.close()
    held = {(c, a): i for i, (c, a) in enumerate(zip(cols["condition"], cols["action"]))}
    assert len(held) == len(loaded)
    for r in loaded.rules:
        i = held[(r.condition, r.action)]
        assert (cols["prediction"][i], cols["fitness"][i], cols["numerosity"][i], cols["experience"][i]) == \
            (r.prediction, r.fitness, r.numerosity, r.experience)
    assert set(cols["origin"]) == {"loaded"} and set(cols["time_stamp"]) == {0}
    states = task.states()
    assert agreement(loaded.learner(), sessions[0].xcs, states) == 1.0  # it answers every state as the rules do
    result = run(spec, tmp_path / "recycled")
    exploit = [i for i, m in enumerate(result.columns["mode"]) if m == "exploit"]
    first = exploit[0]  # after one explore problem of learning, it still walks the rules' shortest way
    assert result.columns["steps"][first] == result.columns["optimal_steps"][first]
    assert sum(result.columns["steps"][i] for i in exploit) <= sum(result.columns["optimal_steps"][i] for i in exploit) + 2
    scratch = run(RunSpec("woods2", seed=3, problems=5))
    assert sum(scratch.columns["steps"][i] for i in exploit) > sum(result.columns["steps"][i] for i in exploit)
    meta = json.loads((tmp_path / "recycled" / "run.json").read_text())
    assert meta["spec"]["init_rules"] == str(converged_rules) and "init_parameters" not in meta["spec"]
    assert "init_rules" in meta["computed_with"]["inputs"]
    # the same seed gives the same run, bit for bit
    again = run(spec)
    assert again.columns == result.columns
    assert again.xcs.population.columns()["condition"].tolist() == result.xcs.population.columns()["condition"].tolist()


def test_reset_parameters_keep_conditions_and_numerosities(converged_rules):
    loaded = rule_tables.read(converged_rules)
    task, sessions, _ = build(RunSpec("woods2", init_rules=str(converged_rules), init_parameters="reset"))
    task.close()
    xcs = sessions[0].xcs
    cols = xcs.population.columns()
    assert sorted(zip(cols["condition"], cols["numerosity"])) == sorted((r.condition, r.numerosity)
                                                                        for r in loaded.rules)
    assert set(cols["prediction"]) == {xcs.config.p_I} and set(cols["experience"]) == {0}


def test_a_spec_without_initial_rules_is_written_as_before():
    data = RunSpec("woods2").to_dict()
    assert "init_rules" not in data and "init_parameters" not in data
    assert RunSpec("woods2", init_rules="x.parquet").to_dict()["init_rules"] == "x.parquet"


def test_compare_grid_recycled_against_scratch(capsys, tmp_path, converged_rules):
    out = tmp_path / "sweep"
    assert cli.main(["compare", "woods2", "--teachers", "none", "--seeds", "2", "--problems", "3", "--workers", "1",
                     "--quiet", "--milestones", "3", "--grid", f"init.rules=none,{converged_rules}",
                     "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "init.rules=none" in text and f"init.rules={converged_rules}" in text
    import pyarrow.parquet as pq

    results = pq.read_table(out / "results.parquet").to_pydict()
    assert set(results["init.rules"]) == {None, str(converged_rules)}
    assert len(set(results["run_id"])) == 4


# -- bad input through the command line ---------------------------------------------------

def test_bad_initial_rules_are_one_line_errors_that_write_nothing(capsys, tmp_path, converged_rules):
    from test_bad_input import untouched

    previous = tmp_path / "out"
    previous.mkdir()
    (previous / "results.csv").write_text("earlier results\n")
    (previous / "notes.txt").write_text("kept\n")
    foreign = tmp_path / "foreign.parquet"
    foreign.write_bytes(bytes(range(256)) * 4)
    npz = tmp_path / "bad.npz"
    npz.write_bytes(b"PK\x03\x04 not really a zip")
    base = ["run", "--problems", "1", "--quiet", "--force", "--out", str(previous)]
    fails(capsys, ["run", "wall_follow", *base[1:], "--init-rules", str(converged_rules)],
          "--init-rules", str(converged_rules), "rules of other bits", "robot0 of task 'wall_follow'")
    fails(capsys, ["run", "woods2", *base[1:], "--init-rules", str(foreign)], "--init-rules", str(foreign),
          "not a rule table")
    fails(capsys, ["run", "woods2", *base[1:], "--init-rules", str(npz)], "--init-rules", str(npz))
    fails(capsys, ["run", "woods2", *base[1:], "--init-rules", str(tmp_path / "missing.csv")], "missing.csv",
          "no such file")
    fails(capsys, ["run", "woods2", *base[1:], "--init-parameters", "reset"], "--init-parameters reset",
          "needs --init-rules")
    fails(capsys, ["run", "woods2", *base[1:], "--init-rules", str(converged_rules), "--init-parameters", "bogus"],
          "--init-parameters", "bogus")
    fails(capsys, ["run", "woods2", *base[1:], "--init-rules", str(converged_rules), "--xcs", "N=10"],
          "--init-rules", "more than N=10")
    untouched(previous)
    fails(capsys, ["compare", "woods2", "--teachers", "none", "--seeds", "1", "--problems", "1", "--workers", "1",
                   "--grid", f"init.rules=none,{foreign}", "--out", str(tmp_path / "sweep")], str(foreign))
    assert not (tmp_path / "sweep" / "runs").exists()


def test_bad_rules_commands_are_one_line_errors(capsys, tmp_path, woods2_run, converged_rules):
    fails(capsys, ["rules", "show", str(tmp_path / "nothing")], "nothing", "no such file")
    fails(capsys, ["rules", "show", str(woods2_run / "results.parquet")], "results.parquet",
          "without a rule table's header")
    fails(capsys, ["rules", "export", str(woods2_run), "--out", str(tmp_path / "rules.xlsx")], "rules.xlsx",
          "--format")
    fails(capsys, ["rules", "compact", str(woods2_run), "--out", str(tmp_path / "x.parquet")], "--out",
          "one --method")
    fails(capsys, ["rules", "compact", str(woods2_run), "--method", "magic"], "--method", "magic")
    fails(capsys, ["rules", "basic", str(woods2_run)], "two or more runs")
    bare = tmp_path / "bare.npz"
    bare.write_bytes((woods2_run / "population.npz").read_bytes())
    fails(capsys, ["rules", "show", str(bare)], "bare.npz", "--task")
    assert cli.main(["rules", "show", str(bare), "--task", "woods2", "--limit", "1"]) == 0
    wall = tmp_path / "wall.txt"
    rule_tables.write(wall_table(rule("1" + "#" * 23, 0)), wall)
    fails(capsys, ["rules", "basic", str(woods2_run), str(wall)], "not of the same bits and actions")
    assert not (tmp_path / "x.parquet").exists() and not (tmp_path / "rules.xlsx").exists()


def test_export_replaces_only_its_own_rule_tables_and_a_source_that_names_its_task_takes_no_other(
        tmp_path, woods2_run, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_text("precious\n")
    for command in (["rules", "export", str(woods2_run), "--out", str(notes)],
                    ["rules", "compact", str(woods2_run), "--method", "filter", "--evaluation-episodes", "0",
                     "--out", str(notes)]):
        assert cli.main(command) == 2
        assert "the file exists and is not a rule table that ics-lab wrote" in capsys.readouterr().err
        assert notes.read_text() == "precious\n"
    table = tmp_path / "rules.csv"
    assert cli.main(["rules", "export", str(woods2_run), "--out", str(table)]) == 0
    assert cli.main(["rules", "export", str(woods2_run), "--out", str(table)]) == 0  # its own: replaced
    assert cli.main(["rules", "export", str(woods2_run), "--out", str(notes), "--force"]) == 0
    assert rule_tables.read(notes).task == "woods2"
    capsys.readouterr()
    assert cli.main(["rules", "show", str(table), "--task", "wall_follow"]) == 2
    assert "holds rules of task 'woods2'; leave --task out" in capsys.readouterr().err
    assert cli.main(["rules", "show", str(woods2_run), "--task", "woods2", "--option", "max_steps=20"]) == 2
    assert "leave --option out" in capsys.readouterr().err
    assert cli.main(["rules", "show", str(table), "--task", "woods2", "--limit", "1"]) == 0  # the same task: fine


def test_a_grid_of_initial_rules_labels_scratch_as_none(tmp_path, woods2_run):
    from ics_lab.sweeps.grid import parse_grid
    from ics_lab.store.populations import load_rules
    from ics_lab.sweeps.sweep import Sweep

    table = tmp_path / "rules.parquet"
    rule_tables.write(load_rules(woods2_run), table)
    sweep = Sweep(RunSpec("woods2", problems=2), ("none",), 1, grid=parse_grid("woods2", [f"init.rules=none,{table}"]))
    assert [label for label, _ in sweep.settings()] == ["init.rules=none", f"init.rules={table}"]
    assert sweep.jobs()[0].name == "none-init.rules=none-s0"
