"""The committed reports say what their records say: each results/**/sweep.md is made again
from its sweep.csv by today's code, and each env config's margin follows the rule from the
records in results/all-tasks/margins (numbers that cannot drift)."""

import os
import re
import sys
from pathlib import Path

import pytest

from torchrl_tawm import read_csv, verdict
from torchrl_tawm.report import markdown_table

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
sys.path.insert(0, str(ROOT / "studies" / "tools"))
REPORTS = sorted(p for p in (ROOT / "results").rglob("sweep.md"))


def env_of(report: Path) -> list[str]:
    """The env config a report names, as overrides: ``env=<name>`` and its ``env.*`` ones."""
    found = re.search(
        r"Env config: `([\w-]+)`((?:(?: with|,) `env\.[^`]+`)*)\.", report.read_text()
    )
    assert found, f"{report} does not name its env config (recipe.study.provenance)"
    return [f"env={found.group(1)}", *re.findall(r"`(env\.[^`]+)`", found.group(2))]


@pytest.mark.parametrize("report", REPORTS, ids=lambda p: str(p.parent.relative_to(ROOT)))
def test_each_report_is_its_records_judged_by_todays_verdict(report):
    from recipe.config import compose_config, env_margin, env_rate_margins

    text = report.read_text()
    assert re.search(r"Commit: `[0-9a-f]{7}", text), f"{report} names no commit"
    assert "Wall time: " in text and text.splitlines()[2].startswith("Command: `")
    # the study's commands: studies/<its folder>/study.sh, or that of the study it is a part of
    folders = [report.parent, *report.parent.parents]
    folders = folders[: folders.index(ROOT / "results")]
    scripts = [ROOT / "studies" / f.relative_to(ROOT / "results") / "study.sh" for f in folders]
    assert any(script.exists() for script in scripts), f"no studies/.../study.sh for {report}"
    cfg = compose_config(env_of(report))
    rows = read_csv(report.with_suffix(".csv"))
    # a study judged by its design's family (merge_sweeps.py --design) is judged so again
    stated = re.search(r"Claims: the \d+ stated in (\S+) \(", text)
    family, margin = None, env_margin(cfg.env)
    if stated:
        from design import family as design_family
        from design import load_design

        design = load_design(ROOT / stated.group(1))
        family, margin = design_family(design), float(design["margin"])
    named = re.search(r"Specialists \(each trained at one Δt, judged there\): (.*?)\. Best ", text)
    specialists = None
    if named:
        specialists = {
            name: float(dt) for name, dt in re.findall(r"(\S+) at ([\d.]+) s", named.group(1))
        }
    claims = verdict(
        rows,
        train_dt=float(cfg.env.default_dt),
        margin=margin,
        family=family,
        specialists=specialists,
    )
    assert markdown_table(rows) in text
    assert "## Claims\n\n" + claims.table() in text
    for metric, margin in env_rate_margins(cfg.env).items():
        rate = verdict(
            rows, train_dt=float(cfg.env.default_dt), margin=margin, metric=metric,
            interval="rate", family=family, specialists=specialists,
        )  # fmt: skip
        assert markdown_table(rows, metric) in text and rate.table() in text


PAIRED = sorted(p for p in (ROOT / "results").rglob("paired.md"))


@pytest.mark.parametrize("report", PAIRED, ids=lambda p: str(p.parent.relative_to(ROOT)))
def test_each_paired_report_is_its_sweeps_judged_again(report, tmp_path, monkeypatch):
    from paired_arms import main

    text = report.read_text()
    command = re.search(r"Command: `python studies/tools/paired_arms.py ([^`]+)`", text)
    assert command, f"{report} does not say how paired_arms.py made it"
    args = command.group(1).split()
    args[args.index("--out") + 1] = str(tmp_path)
    monkeypatch.chdir(ROOT)  # the sweeps' paths are the repository's
    main(args)
    made = (tmp_path / "paired.md").read_text().splitlines()
    kept = text.splitlines()
    assert [line for line in kept if line.startswith("|")] == [
        line for line in made if line.startswith("|")
    ]
    verdicts = [[line for line in lines if "claims;" in line] for lines in (kept, made)]
    assert verdicts[0] == verdicts[1]


def test_reports_are_found():
    assert len(REPORTS) >= 10


@pytest.mark.parametrize(
    "env, baseline_rows",
    [
        ("pendulum", "pendulum/dev-seeds"),
        ("dmc-cartpole-swingup", "dmc-cartpole-swingup/dev-seeds"),
        ("dmc-walker-walk", "dmc-walker-walk/dev-seeds"),
        ("pde-wave", "pde-wave/dev-seeds"),
        ("pde-allen-cahn", "pde-allen-cahn/dev-seeds"),
        ("pde-burgers", "pde-burgers/dev-seeds"),
    ],
)
def test_each_margin_follows_the_rule_from_development_records(env, baseline_rows):
    from margins import margin_by_rule
    from recipe.config import compose_config

    cfg = compose_config([f"env={env}"])
    baseline = read_csv(ROOT / "results" / baseline_rows / "sweep.csv")
    assert {row["episode_set"] for row in baseline} == {"dev"}
    assert {row["seed"] for row in baseline} == {"0", "1", "2"}  # config.yaml's dev_seeds
    random = read_csv(ROOT / "results" / "all-tasks" / "margins" / f"{env}-random-action.csv")
    assert {row["model"] for row in random} == {"random-action"}
    assert {row["episode_set"] for row in random} == {"dev"} and len(random) == 10
    margin, _, _ = margin_by_rule(baseline, random, float(cfg.env.default_dt))
    assert cfg.env.margin == margin


@pytest.mark.parametrize("task", ["faucet-open", "box-close"])
def test_meta_world_success_margins_follow_the_rule_from_published_and_random_records(task):
    from margins import margin_by_rule
    from recipe.config import compose_config, env_rate_margins

    cfg = compose_config(["env=metaworld", f"env.task={task}"])
    published = [
        row
        for row in read_csv(
            ROOT / "results" / "all-tasks" / "margins" / "metaworld-tdmpc2-published.csv"
        )
        if row["task"] == task
    ]
    assert {row["step"] for row in published} == {"100000"} and len(published) == 3
    random = read_csv(
        ROOT / "results" / "all-tasks" / "margins" / f"metaworld-{task}-random-action.csv"
    )
    assert {row["episode_set"] for row in random} == {"dev"} and len(random) == 10
    margin, _, _ = margin_by_rule(published, random, float(cfg.env.default_dt), metric="success")
    assert env_rate_margins(cfg.env) == {"success": margin}


def _reports_text() -> str:
    return "\n".join(report.read_text() for report in [*REPORTS, *PAIRED])


#: the pages whose figures are all checked; the decisions page quotes the studies behind each
#: default, several of them superseded runs that live in git history, not under results/
CHECKED_PAGES = [
    "README.md",
    "docs/results.md",
    "docs/dmc.md",
    "docs/scale-out.md",
    "docs/pde.md",
    "docs/metaworld.md",
    "docs/batched-seeds.md",
]


@pytest.mark.parametrize("page", CHECKED_PAGES)
def test_numbers_in_prose_come_from_the_reports(page):
    # every claim row a page quotes is a report's row, and every signed figure (a difference
    # or a seed's) and every "mean ± half-width" it quotes is in a report
    text = (ROOT / page).read_text().replace("−", "-")
    reports = _reports_text()
    # a claim row: ten cells, the Δt first and the unit's count ("3 seeds", "30 episodes") in one
    rows = [
        line
        for line in text.splitlines()
        if re.match(r"\| \d", line)
        and line.count("|") == 10
        and re.search(r"\| \d+ (seeds|episodes) \|", line)
    ]
    for row in rows:
        assert row in reports, f"{page}: the claim row {row!r} is in no report under results/"
    for figure in re.findall(r"[+-]\d+\.\d{3}\b|\d+\.\d+ ± \d+\.\d+", text):
        assert figure in reports, f"{page} quotes {figure}, which no report under results/ holds"


def test_the_coverage_summary_is_what_its_records_give(tmp_path):
    # results/all-tasks/coverage-summary/summary.md, recomputed from the coverage folders its command names
    import shlex

    import coverage_summary

    committed = (ROOT / "results" / "all-tasks" / "coverage-summary" / "summary.md").read_text()
    command = committed.split("Command: `", 1)[1].split("`", 1)[0]
    entries = shlex.split(command)[2:-2]  # python studies/tools/coverage_summary.py ... --out DIR
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        coverage_summary.main([*entries, "--out", str(tmp_path)])
    finally:
        os.chdir(cwd)
    table = committed.split("| draw |", 1)[1]
    assert (tmp_path / "summary.md").read_text().split("| draw |", 1)[1] == table
    assert (
        len(table.strip().splitlines()) == len(entries) + 2
    )  # the header, the separator, a row each


def test_coverage_summary_refuses_an_entry_without_folder_and_model(tmp_path, capsys):
    import coverage_summary

    with pytest.raises(SystemExit):
        coverage_summary.main(
            ["Wave, paper=results/pde-wave/dev-seeds/coverage", "--out", str(tmp_path)]
        )
    assert (
        "An entry is LABEL=FOLDER:MODEL, got 'Wave, paper=results/pde-wave/dev-seeds/coverage'"
        in (capsys.readouterr().err)
    )


def test_the_pde_pages_plan_probe_table_is_its_record():
    # docs/pde.md's probe of the Wave planners: each cell the mean over runs of plan_probe.csv
    rows = read_csv(ROOT / "results" / "pde-wave" / "plan-probe" / "default" / "plan_probe.csv")
    names = {"TD-MPC2": "baseline", "TAWM-Euler": "tawm-euler"}
    text = (ROOT / "docs" / "pde.md").read_text()
    table = text.split("| Wave, model | Δt [s] |", 1)[1].split("\n\n", 1)[0].splitlines()[2:]
    assert len(table) == 4
    fields = ("action_rms", "spread_rms", "model_prefers_zero", "model_reward_taken",
              "model_reward_zero", "world_reward_taken", "world_reward_zero",
              "world_prefers_zero")  # fmt: skip
    for line in table:
        model, dt, *shown = (c.strip() for c in line.strip("|").split("|"))
        cell = [r for r in rows if r["model"] == names[model] and float(r["dt"]) == float(dt)]
        assert len(cell) == 2, (model, dt)
        for field, value in zip(fields, shown, strict=True):
            mean = sum(float(r[field]) for r in cell) / len(cell)
            if field.endswith("prefers_zero"):
                assert f"{100 * mean:.0f} %" == value, (model, dt, field)
            elif field.endswith("rms"):
                assert f"{mean:.3f}" == value, (model, dt, field)
            else:
                assert f"{mean:.1f}" == value.replace("−", "-"), (model, dt, field)


@pytest.mark.parametrize(
    "module",
    [
        "recipe.study",
        "recipe.coverage",
        "recipe.envs",
        "recipe.sweep",
        "recipe.bandit",
        "pde_action_scale",
        "margins",
        "coverage_summary",
    ],
)
def test_the_protocol_helpers_examples_hold(module):
    # examples/ and studies/ are not collected as doctests (pyproject's testpaths): these are the
    # Examples of the protocol's helpers there (margin rule, provenance, octaves, budgets,
    # the sweep's CSV)
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(module))
    assert result.attempted > 0 and result.failed == 0


@pytest.mark.parametrize(
    "env, label",
    [("pde-wave", "Wave"), ("pde-burgers", "Burgers"), ("pde-allen-cahn", "Allen-Cahn")],
)
def test_the_pde_pages_action_scale_tables_are_their_records(env, label):
    # docs/pde.md's tables of open-loop actions: each cell from action_scale.csv
    cells = {
        (row["policy"], float(row["dt"])): row
        for row in read_csv(ROOT / "results" / "pde" / "action-scale" / "action_scale.csv")
        if row["env"] == env
    }
    text = (ROOT / "docs" / "pde.md").read_text()
    table = text.split(f"| {label}, Δt [s] |", 1)[1].split("\n\n", 1)[0].splitlines()[2:]
    assert len(table) >= 3
    for line in table:
        dt, zero, small, large, uniform, growth, beyond = (
            c.strip() for c in line.strip("|").split("|")
        )
        dt = float(dt.split()[0])
        for policy, shown in (("zero", zero), ("gauss-0.05", small), ("gauss-0.2", large),
                              ("uniform", uniform)):  # fmt: skip
            assert f"{-float(cells[policy, dt]['time_avg_reward']):.2f}" == shown, (policy, dt)
        row = cells["uniform", dt]
        ratio = float(row["last_state_cost"]) / float(row["first_state_cost"])
        assert (f"{ratio:.0f} ×" if ratio >= 10 else f"{ratio:.2f} ×") == growth, (dt, growth)
        assert f"{100 * float(row['value_beyond_support']):.0f} %" == beyond


def test_the_index_of_the_records_is_complete_and_current():
    # results/README.md: a line per results/<task>/<study>/, made from its records and script
    import results_index

    assert results_index.main(["--check"]) == 0, "run python studies/tools/results_index.py"
    text = (ROOT / "results" / "README.md").read_text()
    for study in results_index.study_folders():
        name = str(study.relative_to(ROOT / "results"))
        assert f"| [{name}]({name}/) |" in text
        row = results_index.row(study)
        for report in results_index.reports(study):
            history = report.parent / "history.csv"
            commits = (
                [r["commit"] for r in read_csv(history)]
                if history.is_file()
                else re.findall(r"Commit: `([0-9a-f]{7})", report.read_text())[:1]
            )
            assert commits and all(f"`{commit}`" in row for commit in commits)


def test_the_index_takes_a_reports_commits_and_wall_times_from_its_history(tmp_path, monkeypatch):
    # a report assembled over sessions: its records' runs are history.csv's rows, not its own line
    import results_index

    monkeypatch.setattr(results_index, "ROOT", tmp_path)
    monkeypatch.setattr(results_index, "RESULTS", tmp_path / "results")
    monkeypatch.setattr(results_index, "STUDIES", tmp_path / "studies")
    (tmp_path / "studies" / "task" / "study").mkdir(parents=True)
    (tmp_path / "studies" / "task" / "study" / "study.sh").write_text("#!/bin/bash\n# Asks: Why?\n")
    part = tmp_path / "results" / "task" / "study" / "part"
    part.mkdir(parents=True)
    (part / "sweep.md").write_text("Commit: `ccccccc`. Wall time: 11 s.\n")
    study = part.parent
    assert "`ccccccc` | 11 s |" in results_index.row(study)
    from recipe.study import record_history

    record_history(part, "python examples/main_job.py --seeds 1", ["a-seed1"], 830, "aaaaaaa")
    record_history(part, "python examples/main_job.py --seeds 2", ["a-seed2"], 830, "bbbbbbb")
    (part / "other.md").write_text("Commit: `ccccccc`.\n")  # a second report beside the history
    assert "| `aaaaaaa`, `bbbbbbb` | 830 s, 830 s |" in results_index.row(study)


def test_the_index_refuses_a_study_without_its_question(tmp_path, monkeypatch):
    import results_index

    monkeypatch.setattr(results_index, "STUDIES", tmp_path / "studies")
    study = ROOT / "results" / "pendulum" / "test"
    with pytest.raises(FileNotFoundError, match="has no script"):
        results_index.row(study)
    (tmp_path / "studies" / "pendulum" / "test").mkdir(parents=True)
    (tmp_path / "studies" / "pendulum" / "test" / "study.sh").write_text("#!/bin/bash\n")
    with pytest.raises(ValueError, match="has no '# Asks: ...' line"):
        results_index.row(study)


def _cells(line: str) -> int:
    """The cells of a Markdown table row (``\\|`` is a pipe inside a cell)."""
    return len(re.sub(r"\\\|", "", line).strip().strip("|").split("|"))


TABLE_PAGES = sorted(
    [ROOT / "README.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "results").rglob("*.md")]
)


@pytest.mark.parametrize("page", TABLE_PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_markdown_table_has_its_headers_cell_count(page):
    # a row pasted from another table (README.md once carried a report's budget row and its
    # means header under the claims' header) has another count than the header it sits under
    header = None
    for number, line in enumerate(page.read_text().splitlines(), 1):
        if not line.startswith("|"):
            header = None
        elif header is None:
            header = _cells(line)
        else:
            assert _cells(line) == header, (
                f"{page.relative_to(ROOT)}:{number} has {_cells(line)} cells under a header of "
                f"{header}: {line[:120]}"
            )


@pytest.mark.parametrize("page", CHECKED_PAGES)
def test_figures_on_a_line_that_names_a_report_are_that_reports(page):
    # a line (a table row or a sentence) that links a report quotes that report, not another
    text = (ROOT / page).read_text().replace("−", "-")
    for line in text.splitlines():
        linked = [
            (ROOT / page).parent / target
            for target in re.findall(r"\]\(([^)#]*results/[^)#]+\.md)\)", line)
        ]
        if not linked:
            continue
        named = "\n".join(path.resolve().read_text() for path in linked)
        for figure in re.findall(r"[+-]\d+\.\d{3}\b|\d+\.\d+ ± \d+\.\d+", line):
            assert figure in named, f"{page} quotes {figure} beside {linked}, which lack it"
        for row in re.findall(r"\b(\d+) of (\d+)(?: success)? claims shown", line):
            shown, claims = (int(n) for n in row)
            assert re.search(
                rf"\b{claims - shown} of {claims} claims not shown|every claim shown \({claims}",
                named,
            ), f"{page}: '{shown} of {claims} claims shown' is not what {linked} says"


def test_the_docs_link_every_study():
    docs = "\n".join(p.read_text() for p in (ROOT / "docs").rglob("*.md"))
    for study in sorted(p for p in (ROOT / "results").glob("*/*") if p.is_dir()):
        name = study.relative_to(ROOT / "results").as_posix()
        assert re.search(rf"results/{re.escape(name)}\b", docs), f"no page of docs/ names {name}"


def _ledger() -> list[dict]:
    import yaml

    return yaml.safe_load((ROOT / "studies" / "test-sets.yaml").read_text())["sets"]


def _span(seeds: list[int]) -> str:
    return f"{min(seeds)}-{max(seeds)}"


def _uses_of_held_out_states() -> dict[tuple[str, str], dict[str, set[int]]]:
    """``{(task, initial states): {study: training seeds}}`` of every trained model's rows."""
    uses: dict = {}
    for path in (ROOT / "results").rglob("sweep.csv"):
        task, study = path.relative_to(ROOT / "results").parts[:2]
        for row in read_csv(path):
            if row["episode_set"] == "dev" or row["role"] == "reference":
                continue
            seeds = uses.setdefault((task, row["episode_set"]), {}).setdefault(
                f"{task}/{study}", set()
            )
            seeds.add(int(row["seed"]))
    return uses


def test_the_ledger_accounts_for_every_use_of_held_out_initial_states():
    sets = {(entry["task"], entry["initial_states"]): entry for entry in _ledger()}
    for (task, states), studies in _uses_of_held_out_states().items():
        entry = sets.get((task, states))
        assert entry, (
            f"{sorted(studies)} used {task}'s {states} initial states: no test set says so"
        )
        for study, seeds in studies.items():
            assert study == entry["test"] or study in (entry["reused_by"] or {}), (
                f"{study} trained and evaluated on the test set {entry['name']} without the ledger "
                "saying it spent it (its test) or reused it (development)"
            )
            assert seeds <= set(entry["training_seeds"]), f"{study}: seeds {sorted(seeds)}"


def test_each_test_set_has_one_test_and_its_reuses_say_they_are_development():
    names = [entry["name"] for entry in _ledger()]
    assert len(names) == len(set(names))
    for entry in _ledger():
        reused = entry["reused_by"] or {}
        assert entry["test"] not in reused, entry["name"]
        for study in [entry["test"], *reused] if entry["test"] else list(reused):
            assert (ROOT / "results" / study).is_dir(), f"{entry['name']} names no study {study}"
        for study in reused:
            script = (ROOT / "studies" / study / "study.sh").read_text()
            assert "Development by the ledger" in script and entry["name"] in script, study


#: the fresh sets: (initial states, config.yaml's seed list, its lowest seed, the test's folder)
FRESH_SETS = [("final", "final_seeds", 200, "final"), ("durations", "durations_seeds", 300, "durations-final")]  # fmt: skip


@pytest.mark.parametrize("states, seeds_key, lowest, folder", FRESH_SETS)
def test_a_fresh_set_is_unused_until_its_test_and_the_configs(states, seeds_key, lowest, folder):
    from recipe.config import compose_config

    cfg = compose_config()
    seeds = set(cfg[seeds_key])
    assert min(seeds) >= lowest
    others = [set(cfg[key]) for _, key, _, _ in FRESH_SETS if key != seeds_key]
    assert not any(seeds & other for other in [*others, set(cfg.test_seeds), set(cfg.dev_seeds)])
    sets = [entry for entry in _ledger() if entry["initial_states"] == states]
    assert sets and len({entry["task"] for entry in sets}) == len(sets)  # one per task
    uses = _uses_of_held_out_states()
    for entry in sets:
        assert set(entry["training_seeds"]) <= seeds, entry["name"]
        assert entry["name"] == f"{entry['task']}-{states}-{_span(entry['training_seeds'])}"
        if entry["test"] is None:  # not spent yet: the task's study reports on it once
            assert (entry["task"], states) not in uses, f"{entry['name']} is used, test: null"
        else:
            assert entry["test"] == f"{entry['task']}/{folder}" and not entry["reused_by"]
    # the set's seeds trained nothing before its studies: no other record holds them
    used = {
        int(row["seed"])
        for path in (ROOT / "results").rglob("sweep.csv")
        if path.relative_to(ROOT / "results").parts[1] != folder
        for row in read_csv(path)
    }
    assert not used & seeds, f"a record outside a {folder} study used a seed of {seeds_key}"


def test_the_initial_state_sets_lie_apart():
    from recipe.config import compose_config

    cfg = compose_config()
    # episode i of the k-th Δt starts from base + 1000 k + i: the bases lie far apart
    bases = sorted(int(v) for v in cfg.episode_seeds.values())
    assert all(b - a > 100_000 for a, b in zip(bases, bases[1:], strict=False)), bases
