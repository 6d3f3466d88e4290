"""experiments/study.py: every study's grids compose with its overrides, and a study runs its
grids in order, shares arms between them, snapshots, reports, and resumes on a fresh machine
from its snapshots alone."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig

from sdp_torchrl.recipes import register_resolvers, study_chain, study_overrides

from ..recipes.test_pebble_recipe import TINY

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments"))
import study as study_module  # noqa: E402  (experiments/ is a folder of scripts)

STUDIES = ROOT / "experiments" / "studies"
SEARCH = f"hydra.searchpath=[file://{ROOT / 'recipes' / 'configs'}]"


def _first_point(option: str) -> str:
    """A sweep's first value (``method=rune,surf,mrn`` -> ``method=rune``): compose takes one
    point of a grid, not the sweep."""
    key, _, value = option.partition("=")
    quoted = value.startswith("'")
    return option if quoted or "," not in value or "[" in value else f"{key}={value.split(',')[0]}"


@pytest.mark.parametrize("name", study_module.study_names())
def test_every_study_composes_and_runs_in_its_own_folders(name):
    register_resolvers()  # the run folders' ${slug:...} and ${sdp_name:...}
    study = study_module.load_study(name)
    assert study.title and study.seeds and study.out == study_module.RESULTS / name
    for grid in study.grids:
        command = study_module.grid_command(study, grid, [0], [])
        options = command[command.index("-m") + 1:]
        with initialize_config_dir(config_dir=str(ROOT / "experiments"), version_base="1.3"):
            # An unknown key in a study's overrides fails here, as it would in the run.
            cfg = compose(config_name=grid.grid, return_hydra_config=True,
                          overrides=[SEARCH, *(_first_point(o)
                                               for o in options if not o.startswith("hydra."))])
        HydraConfig.instance().set_config(cfg)
        try:
            run_dir = str(cfg.run_dir)
        finally:
            HydraConfig.instance().cfg = None
        assert run_dir.startswith(f"runs/studies/{name}/{grid.grid}/"), run_dir
        assert cfg.get("reuse", "runs/studies") == "runs/studies" and cfg.seed == 0
        assert study_module.recipe_of(grid.grid) in ("pebble", "sac", "transfer", "deep_tamer")
        assert (ROOT / "recipes" / f"{study_module.recipe_of(grid.grid)}.py").exists()
        for joined in grid.join:
            assert joined in [g.grid for g in study.grids]


def test_a_bad_study_file_is_a_clear_error(tmp_path):
    (tmp_path / "bad.yaml").write_text("title: x\ngrids:\n  - grid: preference_dmcontrol\n"
                                       "    overrides: [seed=3]\n")
    with pytest.raises(SystemExit, match="sets what the study sets itself"):
        study_module.load_study("bad", tmp_path)
    (tmp_path / "typo.yaml").write_text("title: x\ngrid: []\n")
    with pytest.raises(SystemExit, match="unknown keys"):
        study_module.load_study("typo", tmp_path)
    with pytest.raises(SystemExit, match="No study 'nothing'"):
        study_module.load_study("nothing", tmp_path)



def test_a_study_on_a_base_changes_only_the_keys_it_names(tmp_path):
    (tmp_path / "base.yaml").write_text(
        "title: base\nnote: The base.\nseeds: [0, 1, 2]\ngrids:\n"
        "  - grid: preference_dmcontrol\n    overrides: [scale=cpu, sac.activation=tanh, sdp=true]\n"
        "  - grid: scalar_dmcontrol\n    overrides: [sac.activation=tanh]\n")
    (tmp_path / "cell.yaml").write_text(
        "base: base\ntitle: cell\nnote: One change.\n"
        "overrides: [sac.activation=relu, fb.sdp.pretrain=false]\n")
    (tmp_path / "cell_of_cell.yaml").write_text("base: cell\ntitle: x\nseeds: [4]\n"
                                               "overrides: [sdp=false]\n")
    cell = study_module.load_study("cell", tmp_path, tmp_path / "results")
    # The changed key in place, the new key after the base's, every grid; the base's seeds.
    assert [g.overrides for g in cell.grids] == [
        ("scale=cpu", "sac.activation=relu", "sdp=true", "fb.sdp.pretrain=false"),
        ("sac.activation=relu", "fb.sdp.pretrain=false")]
    assert [g.grid for g in cell.grids] == ["preference_dmcontrol", "scalar_dmcontrol"]
    assert cell.note == "One change. The base." and cell.seeds == (0, 1, 2)
    assert cell.title == "cell" and cell.out == tmp_path / "results" / "cell"
    deeper = study_module.load_study("cell_of_cell", tmp_path)
    assert deeper.grids[0].overrides == ("scale=cpu", "sac.activation=relu", "sdp=false",
                                         "fb.sdp.pretrain=false")
    assert deeper.seeds == (4,) and deeper.note == "One change. The base."


@pytest.mark.parametrize("text, error", [
    ("base: nothing\n", "base 'nothing' is not a study"),
    ("base: loop\n", r"base 'loop' closes a circle of bases \(loop -> loop\)"),
    ("base: base\ngrids: [{grid: preference_dmcontrol}]\n", "list only the settings it changes"),
    ("base: base\noverrides: [seed=3]\n", "sets what the study sets itself"),
    ("overrides: [sdp=false]\n", "top-level `overrides` change a `base` study"),
])
def test_a_bad_base_is_a_clear_error(tmp_path, text, error):
    (tmp_path / "base.yaml").write_text("grids: [{grid: preference_dmcontrol}]\n")
    (tmp_path / "loop.yaml").write_text(text)
    with pytest.raises(SystemExit, match=error):
        study_module.load_study("loop", tmp_path)


def test_a_base_that_leads_back_through_another_study_names_the_circle(tmp_path):
    (tmp_path / "one.yaml").write_text("base: two\n")
    (tmp_path / "two.yaml").write_text("base: one\n")
    with pytest.raises(SystemExit, match=r"base 'one' closes a circle of bases \(one -> two -> one\)"):
        study_module.load_study("one", tmp_path)


@pytest.mark.parametrize("name", [n for n in study_module.study_names()
                                  if "base" in yaml.safe_load((STUDIES / f"{n}.yaml").read_text())])
def test_the_package_reads_a_study_on_a_base_as_the_runner_runs_it(name):
    # recipes/demo.py --cell reads the cells through study_overrides: it must give the
    # first grid's overrides the runner would run.
    assert study_overrides(name, STUDIES) == study_module.load_study(name).grids[0].overrides
    chain = study_chain(name, STUDIES)
    assert chain[0][0].stem == name and "grids" in chain[-1][1] and len(chain) >= 2


@pytest.mark.timeout(600)
def test_a_study_runs_shares_arms_snapshots_reports_and_resumes(tmp_path):
    studies, results = tmp_path / "studies", tmp_path / "results"
    studies.mkdir()
    (studies / "smoke.yaml").write_text(
        "title: smoke\nseeds: [0, 1, 2]\ngrids:\n"
        "  - {grid: ablation_zero_init, overrides: [scale=cpu, task=cartpole_scalar]}\n"
        "  - {grid: ablation_no_relabel, overrides: [scale=cpu, task=cartpole_scalar]}\n")
    # One job: the runs go one after the other in the multirun's own process (the process
    # pool is tested by test_runner.py), which spares each call two pool workers' start-up.
    cmd = [sys.executable, "experiments/study.py", "smoke", "--seeds", "0", "--jobs", "1",
           "--workdir", str(tmp_path), "--studies", str(studies), "--results", str(results),
           "--extra", *TINY, "variant=sdp,baseline"]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=590)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    out = results / "smoke"
    trained = sorted((out / "runs" / "ablation_zero_init").rglob("summary.json"))
    copied = sorted((out / "runs" / "ablation_no_relabel").rglob("summary.json"))
    assert len(trained) == len(copied) == 2
    assert not any((p.parent / "REUSED_FROM").exists() for p in trained)
    assert all((p.parent / "REUSED_FROM").exists() for p in copied)
    for grid in ("ablation_zero_init", "ablation_no_relabel"):
        rows = [line for line in (out / f"{grid}_cpu.md").read_text().splitlines()
                if line.startswith("| dmc:cartpole-swingup")]
        assert len(rows) == 1, rows  # the SDP arm against its baseline, one row
        assert "R-PEBBLE [baseline]" in rows[0] and "SDP + R-PEBBLE [sdp]" in rows[0]
        assert (out / f"{grid}_cpu_dmc_cartpole-swingup.png").exists()
    readme = (out / "README.md").read_text()
    assert "task=cartpole_scalar" in readme and str(ROOT) not in readme

    for path in trained:  # each run knows its speed and how busy the machine was
        speed = json.loads(path.read_text())["speed"]
        assert speed["env_steps_per_s"]["feedback_phase"] > 0 and speed["cores"] >= 1
        assert speed["load_start"] >= 0 and speed["load_end"] >= 0
    assert "## Speed" in readme
    # It names the commit to check out (code_commit), not the code's tree hash.
    from sdp_torchrl.training import code_commit

    assert f"commit `{code_commit()}`" in readme and "tree-" not in readme
    # It lists the whole study at the study's seeds, not the smoke call's seeds or schedule.
    listed = [line for line in readme.splitlines() if "--config-name" in line]
    assert len(listed) == 2 and all("seed=0,1,2" in line and "learning_steps=800" not in line
                                    for line in listed)

    # A fresh machine: the run folders are gone, only the snapshots remain. The same
    # command trains nothing; every run is taken from its restored snapshot.
    shutil.rmtree(tmp_path / "runs")
    before = {p: p.read_bytes() for p in sorted((out / "runs").rglob("*")) if p.is_file()}
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=590)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "2 snapshots restored" in proc.stdout
    rerun = sorted((tmp_path / "runs" / "studies" / "smoke").glob("ablation_*/cpu/**/summary.json"))
    assert len(rerun) == 4 and all((p.parent / "REUSED_FROM").exists() for p in rerun)
    assert not list((tmp_path / "runs" / "studies" / "smoke").rglob("checkpoint"))  # none trained
    after = {p: p.read_bytes() for p in sorted((out / "runs").rglob("*")) if p.is_file()}
    assert after.keys() == before.keys()
    assert all(after[p] == before[p] for p in before if p.name == "metrics.csv")

    # --report-only on a machine with the snapshots and no runs still writes the reports.
    shutil.rmtree(tmp_path / "runs")
    for report in out.glob("ablation_*_cpu.md"):
        report.unlink()
    proc = subprocess.run([*cmd, "--report-only"], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (out / "ablation_zero_init_cpu.md").exists() and (out / "ablation_no_relabel_cpu.md").exists()


def _finished_run(folder, reused_from=None):
    folder.mkdir(parents=True)
    for name in ("config.yaml", "metrics.csv", "summary.json"):
        (folder / name).write_text(name)
    if reused_from:
        (folder / "REUSED_FROM").write_text(reused_from)


def test_snapshot_keeps_arms_shared_from_another_grid_and_skips_the_grids_own(tmp_path):
    # A fresh machine: the phases grid's snapshots were restored, and the zero-init grid
    # reused its SDP arm from them, and its zero-init arm from its own restored snapshot.
    (tmp_path / "s.yaml").write_text("grids: [{grid: ablation_zero_init}]\n")
    study = study_module.load_study("s", tmp_path, tmp_path / "results")
    workdir, out = tmp_path / "work", study.out
    grid = workdir / "runs" / "studies" / "s" / "ablation_zero_init" / "cpu"
    restored = "runs/studies/_snapshots/s"
    _finished_run(grid / "sdp" / "seed0", f"{restored}/ablation_phases/cpu/sdp/seed0")
    # Its own snapshot, named relative to the workdir and absolutely: both skipped.
    _finished_run(grid / "zero_init" / "seed0", f"{restored}/ablation_zero_init/cpu/zero_init/seed0")
    _finished_run(grid / "zero_init" / "seed2",
                  str(workdir / restored / "ablation_zero_init" / "cpu" / "zero_init" / "seed2"))
    _finished_run(grid / "zero_init" / "seed1")  # trained here
    # Copied from its own grid's snapshot of another run: kept, it is not this run's.
    _finished_run(grid / "zero_init" / "seed3", f"{restored}/ablation_zero_init/cpu/zero_init/seed1")
    assert study_module.snapshot(study, "ablation_zero_init", workdir) == 3
    kept = sorted(str(p.parent.relative_to(out / "runs" / "ablation_zero_init"))
                  for p in (out / "runs").rglob("summary.json"))
    assert kept == ["cpu/sdp/seed0", "cpu/zero_init/seed1", "cpu/zero_init/seed3"]
    assert (out / "runs" / "ablation_zero_init" / "cpu" / "sdp" / "seed0" / "REUSED_FROM").exists()


def test_the_summary_has_one_row_per_comparison_beside_the_papers(tmp_path):
    import yaml

    from sdp_torchrl.analysis import welch_test

    grid = tmp_path / "headline" / "runs" / "preference_dmcontrol" / "cpu"
    for sdp, finals in ((False, [1.0, 3.0]), (True, [4.0, 8.0])):
        for seed, final in enumerate(finals):
            run = grid / f"sdp{sdp}" / f"seed{seed}"
            run.mkdir(parents=True)
            (run / "config.yaml").write_text(yaml.safe_dump({
                "env_id": "dmc:cartpole-swingup", "seed": seed, "method": "pebble",
                "feedback": "preference", "sdp": sdp,
                "resolved_feedback": {"queries": {"budget": 48},
                                      "schedule": {"random_steps": 10_000, "unsup_steps": 0}}}))
            (run / "metrics.csv").write_text("step,key,value,wall_time\n"
                                             f"10000,eval/score,0,0\n20000,eval/score,{final},0\n")
            (run / "summary.json").write_text(json.dumps({"steps": 20_000}))
    (tmp_path / "empty" / "runs").mkdir(parents=True)  # no finished run: no row
    text = study_module.summary(tmp_path)
    rows = [line for line in text.splitlines() if line.startswith("| [")]
    assert len(rows) == 1 and (tmp_path / "README.md").read_text() == text
    assert (tmp_path / "summary.png").stat().st_size > 0
    # By hand: 2 ± 1.96 * 1 / sqrt(2) = 1.4; 6 ± 1.96 * 2 / sqrt(2) = 2.8; the learning
    # window (after 10k) holds only the final evaluation, so its p is the final's.
    p = welch_test([4.0, 8.0], [1.0, 3.0])
    assert (f"| PEBBLE | SDP + PEBBLE | 2 / 2 | 2.0 ± 1.4 | 6.0 ± 2.8 | {p:.3f} | {p:.3f} | "
            f"{p:.3f} | 226.4, 533.9 |") in rows[0]


@pytest.mark.skipif(not (ROOT / ".git").exists(), reason="needs the git checkout")
def test_the_snapshots_are_not_ignored_by_git():
    # They are what a fresh machine resumes and reports from: an ignored one is never committed.
    snapshot = study_module.RESULTS / "s" / "runs" / "grid" / "cpu" / "seed0" / "summary.json"
    ignored = subprocess.run(["git", "check-ignore", "-q", str(snapshot)], cwd=ROOT)
    assert ignored.returncode == 1, "results/studies/*/runs/ is ignored: see .gitignore"


def test_a_variant_runs_and_reports_in_its_own_folders():
    study = study_module.load_study("metaworld_preference")
    variant = study.variant("100k", ["fb.schedule.learning_steps=48000"])
    assert variant.folder == "metaworld_preference_100k"
    assert variant.out == study_module.RESULTS / "metaworld_preference_100k"
    command = study_module.grid_command(variant, variant.grids[0], [0], [])
    assert "fb.schedule.learning_steps=48000" in command
    assert any(o.startswith("run_dir='runs/studies/metaworld_preference_100k/") for o in command)
    # Without a label, other settings would land in the study's own folders: refused.
    with pytest.raises(SystemExit, match="--label"):
        study_module.main(["metaworld_preference", "--extra", "fb.schedule.learning_steps=48000"])


@pytest.mark.parametrize("version, later", [("tree-0123456789ab", True), ("0a75c36", False)])
def test_the_readme_says_a_later_commit_resumes_only_runs_versioned_by_tree(tmp_path, version,
                                                                            later):
    (tmp_path / "s.yaml").write_text(
        "title: s\ngrids:\n  - {grid: preference_dmcontrol, overrides: [scale=cpu]}\n")
    study = study_module.load_study("s", tmp_path, tmp_path / "results")
    run = study.out / "runs" / "preference_dmcontrol" / "seed0"
    run.mkdir(parents=True)
    (run / "config.yaml").write_text(yaml.safe_dump({"code_version": version,
                                                     "code_commit": "0a75c36"}))
    readme = study_module.write_readme(study).read_text()
    assert "commit `0a75c36`" in readme
    assert ("a later one whose `src/` and `recipes/` are unchanged" in readme) is later
    assert ("only that commit matches" in readme) is not later


def test_the_speed_table_flags_runs_under_70_percent_of_the_fastest(tmp_path):

    study = study_module.Study(name="s", title="s", seeds=(0,), grids=(), out=tmp_path)
    for seed, rate in enumerate((80.0, 57.0, 55.0)):
        run = tmp_path / "runs" / "g" / f"seed{seed}"
        run.mkdir(parents=True)
        (run / "summary.json").write_text(json.dumps({"steps": 10, "speed": {
            "env_steps_per_s": {"feedback_phase": rate}, "load_start": 0.1, "load_end": 3.2}}))
    rows = {line.split("|")[1].strip(): line for line in study_module.speed_lines(study)
            if line.startswith("| g/")}
    assert "slow" not in rows["g/seed0"] and "slow" not in rows["g/seed1"]  # 71% of 80
    assert "**slow**" in rows["g/seed2"] and "| 55.0 | 0.1 | 3.2 |" in rows["g/seed2"]
