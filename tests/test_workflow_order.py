"""The workflow is correct whatever order a scheduler picks among ready jobs, and the README's two
invocations plan the same work (issue 26).

On 0ca6acc the greedy scheduler of ``neuroadapt run`` started the derivatives' description (a job with no
input) before the simulation, which then found its dataset folder no longer empty and refused it, for ever.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import PROJECT_ROOT, SNAKEMAKE, fresh_clone, readme_command

import mini_study
from pipeline.simulate.dataset import simulate_dataset

#: The jobs that make a simulated dataset; every other job writes into its folder.
SIMULATING = {"train_conflict_net", "simulate"}


def _job_graph(workdir: Path) -> tuple[dict[str, str], set[tuple[str, str]]]:
    """The jobs Snakemake plans in ``workdir`` (its rule, by node) and their edges (from, to)."""
    result = subprocess.run([*SNAKEMAKE, "--cores", "2", "--dag"], cwd=workdir, capture_output=True, text=True,
                            timeout=300, check=False)
    assert result.returncode == 0, result.stderr[-4000:]
    rules = dict(re.findall(r'^\s*(\d+)\[label = "(\w+)', result.stdout, flags=re.M))
    edges = set(re.findall(r"^\s*(\d+) -> (\d+)", result.stdout, flags=re.M))
    return rules, edges


def _ancestors(node: str, edges: set[tuple[str, str]]) -> set[str]:
    found, frontier = set(), {node}
    while frontier:
        frontier = {a for a, b in edges if b in frontier} - found
        found |= frontier
    return found


def test_every_job_waits_for_the_simulated_dataset(tmp_path):
    """In a fresh clone, every job but the simulation's own comes after the simulation: no order a
    scheduler may pick writes into the dataset's folder before the simulator has written it whole."""
    rules, edges = _job_graph(fresh_clone(tmp_path))
    (simulate,) = [node for node, rule in rules.items() if rule == "simulate"]
    early = sorted(rule for node, rule in rules.items() if rule not in SIMULATING and simulate not in _ancestors(node, edges))
    assert len(rules) > 50 and early == []


def _planned(result: subprocess.CompletedProcess) -> list[str]:
    """The job counts of a dry run's table, one line per rule."""
    assert result.returncode == 0, result.stderr[-4000:]
    table = (result.stdout + result.stderr).split("Job stats:")[1].split("total")[0]
    return sorted(line.split()[0] + " " + line.split()[1] for line in table.splitlines()[3:] if line.strip())


def test_the_readmes_two_invocations_plan_the_same_jobs(tmp_path):
    """``neuroadapt run -n`` and the README's ``snakemake --cores 2 …`` with ``-n``, each in a fresh clone."""
    ours = readme_command("run", "-n", cwd=fresh_clone(tmp_path / "a"), timeout=300)
    theirs = subprocess.run([*SNAKEMAKE, "--cores", "2", "--keep-going", "--rerun-incomplete", "--scheduler", "greedy",
                             "-n"], cwd=fresh_clone(tmp_path / "b"), capture_output=True, text=True, timeout=300,
                            check=False)
    assert _planned(ours) == _planned(theirs)
    assert "simulate 1" in _planned(ours) and "bids_description 1" in _planned(ours)


def _order(result: subprocess.CompletedProcess) -> list[str]:
    return re.findall(r"^(?:local)?(?:rule|checkpoint) (\w+):", result.stdout + result.stderr, flags=re.M)


def _group_tables(manifest: Path) -> dict[str, bytes]:
    group = manifest.parent / "dataset" / "derivatives" / "neuroadapt" / "group"
    return {str(path.relative_to(group)): path.read_bytes() for path in sorted(group.rglob("*.tsv"))}


@pytest.mark.slow
def test_both_schedulers_simulate_first_and_agree(mini_from_nothing, tmp_path):
    """The mini preset from nothing, with ``neuroadapt run``'s greedy scheduler (``mini_from_nothing``) and
    with Snakemake's ILP scheduler: both simulate before anything else and write the same group tables."""
    greedy_manifest, greedy = mini_from_nothing
    ilp_manifest = mini_study.to_simulate(tmp_path, mini_study.ONE)
    ilp = readme_command("run", "--manifest", "m.yaml", "--scheduler", "ilp", cwd=tmp_path, timeout=1500)
    assert ilp.returncode == 0, ilp.stdout[-4000:] + ilp.stderr[-4000:]
    for result in (greedy, ilp):
        assert _order(result)[:2] == ["train_conflict_net", "simulate"]
        assert "bids_description" in _order(result)
    ours, theirs = _group_tables(greedy_manifest), _group_tables(ilp_manifest)
    assert len(ours) >= 8 and ours == theirs


@pytest.mark.slow
def test_a_simulation_refused_says_who_wrote_the_files_and_its_advice_works(tmp_path):
    """A dataset folder that holds the workflow's outputs: the refusal names the jobs whose outputs they are,
    and following its advice (remove the folder) lets the simulation go on."""
    out = tmp_path / "simulated"
    (out / "derivatives" / "neuroadapt-logs" / "bids_description").mkdir(parents=True)
    (out / "derivatives" / "neuroadapt-logs" / "bids_description" / "group.log").write_text("")
    (out / "derivatives" / "neuroadapt").mkdir()
    (out / "derivatives" / "neuroadapt" / "dataset_description.json").write_text("{}")
    with pytest.raises(Exception, match=r"2 of the workflow's outputs \(from its jobs: bids_description\).*"
                                        rf"remove the folder \(rm -r {re.escape(str(out))}\)") as refused:
        simulate_dataset("mini", out, seed=mini_study.SEED)
    assert str(out) in str(refused.value)
    shutil.rmtree(out)  # the advice
    assert simulate_dataset("mini", out, seed=mini_study.SEED, n_jobs=2) == out / "data_manifest.yaml"
    assert (out / "dataset_description.json").is_file()


def test_the_paper_preset_is_one_command(tmp_path):
    """``neuroadapt run --preset paper`` plans the study-sized dataset's simulation and every stage on it."""
    if (PROJECT_ROOT / "data" / "simulated-paper").exists():
        pytest.skip("this checkout holds a paper run: the plan would be what is left of it")
    result = readme_command("run", "--preset", "paper", "-n", cwd=tmp_path, timeout=300)
    planned = dict(line.split() for line in _planned(result))
    assert planned["simulate"] == "1" and planned["clean"] == "42" and planned["report"] == "1"
    assert str(PROJECT_ROOT / "data" / "simulated-paper" / "derivatives" / "neuroadapt" / "report.html") in result.stdout
