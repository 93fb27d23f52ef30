"""The SLURM profile is a valid Snakemake profile for this workflow."""

from __future__ import annotations

import subprocess
import sys

import yaml
from conftest import PROJECT_ROOT

PROFILE = PROJECT_ROOT / "profiles" / "slurm"


def test_profile_names_only_rules_the_workflow_has():
    config = yaml.safe_load((PROFILE / "config.yaml").read_text())
    assert config["executor"] == "slurm"
    rules = subprocess.run([sys.executable, "-m", "snakemake", "--list-rules"], cwd=PROJECT_ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    assert set(config["set-resources"]) <= set(rules)
    assert set(config["groups"]) <= set(rules)


def test_plans_with_the_slurm_executor():
    result = subprocess.run([sys.executable, "-m", "snakemake", "--profile", str(PROFILE), "-n"], cwd=PROJECT_ROOT,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "train_conflict_net" in result.stdout + result.stderr
