"""The data manifest: loading, the check that reports every problem at once, and its description."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from manifest_files import dataset  # noqa: F401 (a fixture)
from manifest_files import CL, CL_ROBOT, EO, problem_at, problems_of, touch, write_manifest

from pipeline.cli import main
from pipeline.config.check import load_manifest
from pipeline.config.describe import describe_manifest
from pipeline.config.model import ROLES, ManifestError
from pipeline.config.parameters import Parameters
from pipeline.errors import InputError

PROJECT_ROOT = Path(__file__).resolve().parents[3]


def test_default_manifest_names_the_bundled_dataset():
    manifest = load_manifest(PROJECT_ROOT / "data_manifest.yaml")
    assert manifest.simulate is not None
    assert (manifest.simulate.preset, manifest.simulate.seed) == ("quick", 42)
    assert manifest.root == PROJECT_ROOT / "data" / "simulated-quick"
    assert manifest.derivatives == manifest.root / "derivatives"
    assert [p.id for p in manifest.participants] == ["01", "02", "03", "04", "05"]
    assert all(p.exclude is None for p in manifest.participants)
    for participant in manifest.participants:
        sub = f"sub-{participant.id}"
        assert tuple(participant.recordings) == ROLES
        for role, recording in participant.recordings.items():
            task = "rest" if role.startswith("eyes") else "singularity"
            assert recording.eeg == manifest.root / sub / "eeg" / f"{sub}_task-{task}_acq-{role}_eeg.vhdr"
            expected_robot = (manifest.root / sub / "beh" / f"{sub}_task-{task}_acq-{role}_robot.mcap"
                              if task == "singularity" else None)
            assert recording.robot == expected_robot
    assert manifest.questionnaire == manifest.root / "phenotype" / "questionnaire.tsv"
    assert len(manifest.input_files()) == 5 * 6 + 1
    assert manifest.parameters == Parameters()


def test_default_manifest_comments_show_the_study_defaults(tmp_path):
    """Uncommenting the manifest's parameters block changes nothing: it shows the defaults, every section."""
    text = (PROJECT_ROOT / "data_manifest.yaml").read_text()
    block = text[text.index("# parameters:"):]
    assert all(f"#   {section}:" in block for section in vars(Parameters()))
    uncommented = text.replace(block, "\n".join(line[2:] for line in block.splitlines()))
    # The copy sits elsewhere, so its dataset is missing: the simulate block allows that.
    manifest = load_manifest(write_manifest(tmp_path, uncommented))
    assert "\nparameters:\n" in uncommented
    assert manifest.parameters == Parameters()


def test_paths_resolve_against_the_manifest_folder(tmp_path, dataset, monkeypatch):
    path = write_manifest(tmp_path, """
        dataset: {root: rec, derivatives: rec/out}
        participants:
          - id: "01"
            recordings:
              eyesopen: {eeg: sub-01/eo.vhdr}
              openloop: {eeg: sub-01/ol.vhdr, robot: sub-01/ol.mcap}
        questionnaire: q.tsv
    """)
    monkeypatch.chdir(dataset / "sub-01")
    manifest = load_manifest(path)
    assert manifest.root == dataset and manifest.derivatives == dataset / "out"
    recordings = {rec.role: rec for _, rec in manifest.recordings()}
    assert recordings["openloop"].eeg == dataset / "sub-01" / "ol.vhdr"
    assert recordings["openloop"].robot == dataset / "sub-01" / "ol.mcap"
    assert recordings["eyesopen"].robot is None
    assert manifest.questionnaire == dataset / "q.tsv"
    assert manifest.missing_files() == []
    assert manifest.participants[0].missing_roles == ("eyesclosed", "closedloop")
    described = describe_manifest(manifest)
    assert "sub-01: eyesopen, openloop (+ robot log); no eyesclosed, closedloop recording" in described


def test_every_problem_is_reported_at_once_with_its_key_path(tmp_path, dataset):
    path = write_manifest(tmp_path, """
        dataset: {root: rec}
        participants:
          - id: "01"
            recordings:
              eyesopen: {eeg: sub-01/eo.vhdr}
          - id: "02"
            recordings:
              eyesopen: {eeg: sub-02/eo.vhdr}
          - id: "03"
            recordings:
              closedloop: {eeg: sub-03/cl.vhdr, robot: sub-03/cl.mcap}
          - id: "01"
            recordings: {eyesopen: {eeg: 5}}
        parameters:
          resample: {sfreq: fast}
    """)
    problems = problems_of(path)
    assert len(problems) == 5, problems
    eeg = problem_at(problems, "participants[2].recordings.closedloop.eeg")
    assert f"file not found: {dataset / 'sub-03' / 'cl.vhdr'}" in eeg and "(line 12)" in eeg
    assert str(dataset / "sub-03" / "cl.mcap") in problem_at(problems, "participants[2].recordings.closedloop.robot")
    assert "duplicate id '01' (also participants[0])" in problem_at(problems, "participants[3].id")
    assert "must be non-empty text" in problem_at(problems, "participants[3].recordings.eyesopen.eeg")
    assert "must be a number, not text" in problem_at(problems, "parameters.resample.sfreq")


@pytest.mark.parametrize(("block", "keypath", "guess"), [
    ("paramters: {}", "paramters", "parameters"),
    ("parameters: {bandpas: {l_freq: 1.0}}", "parameters.bandpas", "bandpass"),
    ("parameters: {bandpass: {l_frq: 1.0}}", "parameters.bandpass.l_frq", "l_freq"),
    ("datset: {}", "datset", "dataset"),
])
def test_unknown_key_suggests_the_nearest(tmp_path, dataset, block, keypath, guess):
    path = write_manifest(tmp_path, f"""
        dataset: {{root: rec}}
        participants:
          - id: "01"
            recordings: {{eyesopen: {{eeg: sub-01/eo.vhdr}}}}
        {block}
    """)
    assert f"did you mean {guess!r}?" in problem_at(problems_of(path), keypath)


def test_unknown_role_and_file_kind_suggest_the_nearest(tmp_path, dataset):
    path = write_manifest(tmp_path, """
        dataset: {root: rec}
        participants:
          - id: "01"
            recordings:
              eyesopen: {eeg: sub-01/eo.vhdr}
              closedlop: {eeg: sub-01/ol.vhdr}
              openloop: {eeg: sub-01/ol.vhdr, robott: sub-01/ol.mcap}
            exclud: "typo"
    """)
    problems = problems_of(path)
    assert "'closedloop'" in problem_at(problems, "participants[0].recordings.closedlop")
    assert "'robot'" in problem_at(problems, "participants[0].recordings.openloop.robott")
    assert "'exclude'" in problem_at(problems, "participants[0].exclud")


@pytest.mark.parametrize(("id_text", "message"), [
    ("1", 'must be quoted text, e.g. id: "01"'),
    ('"sub-01"', "is not a BIDS label"),
    ('"0 1"', "is not a BIDS label"),
])
def test_participant_ids_are_bids_labels(tmp_path, dataset, id_text, message):
    path = write_manifest(tmp_path, f"""
        dataset: {{root: rec}}
        participants:
          - id: {id_text}
            recordings: {{eyesopen: {{eeg: sub-01/eo.vhdr}}}}
    """)
    assert message in problem_at(problems_of(path), "participants[0].id")


def test_wrong_types_and_required_keys(tmp_path, dataset):
    path = write_manifest(tmp_path, """
        dataset: rec
        participants: {id: "01"}
        parameters:
          bands: {theta: [8.0, 4.0], alpha: [8.0]}
          channel: 3
          epochs: {n_segments: 3.5}
    """)
    problems = problems_of(path)
    assert "must be a mapping" in problem_at(problems, "dataset")
    assert "must be a non-empty list" in problem_at(problems, "participants")
    assert "lower edge 8.0 Hz must be below upper edge 4.0 Hz" in problem_at(problems, "parameters.bands.theta")
    assert "a list of 2 numbers" in problem_at(problems, "parameters.bands.alpha")
    assert "must be text" in problem_at(problems, "parameters.channel")
    assert "must be a whole number" in problem_at(problems, "parameters.epochs.n_segments")

    path = write_manifest(tmp_path, "questionnaire: q.tsv\n")
    problems = problems_of(path)
    assert "required key is missing" in problem_at(problems, "dataset")
    assert "required key is missing" in problem_at(problems, "participants")


def test_repeated_key_is_an_error(tmp_path, dataset):
    path = write_manifest(tmp_path, """
        dataset: {root: rec}
        participants:
          - id: "01"
            recordings:
              eyesopen: {eeg: sub-01/eo.vhdr}
              eyesopen: {eeg: sub-02/eo.vhdr}
    """)
    line = problem_at(problems_of(path), "participants[0].recordings.eyesopen")
    assert "given twice" in line and "(line 7)" in line


def test_parameters_override_the_study_values(tmp_path, dataset):
    path = write_manifest(tmp_path, """
        dataset: {root: rec}
        participants:
          - id: "01"
            recordings: {eyesopen: {eeg: sub-01/eo.vhdr}}
        parameters:
          bandpass: {l_freq: 1}
          bands: {theta: [4, 7]}
    """)
    manifest = load_manifest(path)
    assert manifest.parameters.bandpass.l_freq == 1.0 and isinstance(manifest.parameters.bandpass.l_freq, float)
    assert manifest.parameters.bandpass.h_freq == Parameters().bandpass.h_freq
    assert manifest.parameters.bands["theta"] == (4.0, 7.0)
    assert manifest.parameters.bands["alpha"] == Parameters().bands["alpha"]
    described = describe_manifest(manifest)
    assert "bandpass.l_freq = 1.0 (study: 2.0)" in described
    assert "theta" in described.split("except", 1)[1]


def test_missing_files_are_fine_when_they_will_be_simulated(tmp_path):
    path = write_manifest(tmp_path, """
        dataset: {root: sim}
        simulate: {preset: quick, seed: 7}
        participants:
          - id: "01"
            recordings:
              eyesopen: {eeg: sub-01/eeg/sub-01_task-rest_acq-eyesopen_eeg.vhdr}
              closedloop: {eeg: sub-01/eeg/sub-01_task-singularity_acq-closedloop_eeg.vhdr,
                           robot: sub-01/beh/sub-01_task-singularity_acq-closedloop_robot.mcap}
        questionnaire: phenotype/questionnaire.tsv
    """)
    manifest = load_manifest(path)
    assert manifest.simulate.seed == 7
    assert manifest.missing_files() == [tmp_path / "sim" / name for name in
                                        (EO, CL, CL_ROBOT, "phenotype/questionnaire.tsv")]
    described = describe_manifest(manifest)
    assert "4 of 4 input files are missing (sub-01 and the questionnaire)" in described
    assert "`snakemake` or `neuroadapt run` will simulate them" in described
    assert "preset quick, seed 7" in described

    touch(tmp_path / "sim", EO, CL, CL_ROBOT)
    assert "1 of 4 input files are missing (the questionnaire)" in describe_manifest(load_manifest(path))
    touch(tmp_path / "sim", "phenotype/questionnaire.tsv")
    assert "all 4 input files exist" in describe_manifest(load_manifest(path))

    # Without the simulate block the same manifest is an error naming each file.
    path.write_text(path.read_text().replace("simulate: {preset: quick, seed: 7}\n", ""))
    (tmp_path / "sim" / CL_ROBOT).unlink()
    problems = problems_of(path)
    assert len(problems) == 1
    assert str(tmp_path / "sim" / CL_ROBOT) in problem_at(problems, "participants[0].recordings.closedloop.robot")


def test_files_to_simulate_are_those_the_simulator_writes(tmp_path):
    """The simulation's jobs write the simulator's own names for its own participants: a manifest that expects
    other files from it is refused before any work, each such file named with what the simulator writes."""
    path = write_manifest(tmp_path, """
        dataset: {root: sim}
        simulate: {preset: mini, seed: 7}
        participants:
          - id: "01"
            recordings:
              eyesopen: {eeg: sub-01/eo.vhdr}
              closedloop: {eeg: sub-01/eeg/sub-01_task-singularity_acq-closedloop_eeg.vhdr}
          - id: "A1"
            recordings: {eyesclosed: {eeg: sub-A1/ec.vhdr}}
        questionnaire: answers.tsv
    """)
    problems = problems_of(path)
    assert len(problems) == 3, problems
    assert "the simulator writes the eyesopen eeg file as " + EO in problem_at(
        problems, "participants[0].recordings.eyesopen.eeg")
    assert "the mini preset simulates no participant 'A1' (it has 01…03)" in problem_at(
        problems, "participants[1].recordings.eyesclosed.eeg")
    assert "the simulator writes the questionnaire as phenotype/questionnaire.tsv" in problem_at(
        problems, "questionnaire")
    touch(tmp_path / "sim", "sub-01/eo.vhdr", "sub-A1/ec.vhdr", "answers.tsv")  # files that exist are read as they are
    assert load_manifest(path).simulate.preset == "mini"


def test_unknown_simulation_preset(tmp_path):
    path = write_manifest(tmp_path, """
        dataset: {root: sim}
        simulate: {preset: quik, seed: -1}
        participants:
          - id: "01"
            recordings: {eyesopen: {eeg: eo.vhdr}}
    """)
    problems = problems_of(path)
    assert len(problems) == 2, problems  # the files are still allowed to be missing
    assert "choose one of quick, paper" in problem_at(problems, "simulate.preset")
    assert "≥ 0" in problem_at(problems, "simulate.seed")


def test_excluded_participants_are_listed_with_their_reason(tmp_path, dataset):
    path = write_manifest(tmp_path, """
        dataset: {root: rec}
        participants:
          - id: "01"
            recordings: {eyesopen: {eeg: sub-01/eo.vhdr}}
          - id: "02"
            recordings: {eyesopen: {eeg: sub-02/lost.vhdr}}
            exclude: "recording lost"
    """)
    manifest = load_manifest(path)
    assert [p.id for p, _ in manifest.recordings()] == ["01"]
    assert [p.id for p, _ in manifest.recordings(include_excluded=True)] == ["01", "02"]
    described = describe_manifest(manifest)
    assert "sub-02: excluded: recording lost" in described
    assert "2 (1 included, 1 excluded)" in described


def test_yaml_syntax_error_names_the_line(tmp_path):
    path = write_manifest(tmp_path, "dataset:\n  root: rec\nparticipants: [\n  - id: 1\n")
    with pytest.raises(InputError, match=r"YAML syntax error at line \d+, column \d+") as info:
        load_manifest(path)
    assert info.value.path == str(path)
    with pytest.raises(InputError, match="no such manifest file"):
        load_manifest(tmp_path / "absent.yaml")
    with pytest.raises(InputError, match="the manifest is empty"):
        load_manifest(write_manifest(tmp_path, "# nothing\n", name="empty.yaml"))


def test_cli_check_manifest(tmp_path, dataset, capsys):
    bad = write_manifest(tmp_path, """
        dataset: {root: rec}
        participants:
          - id: "01"
            recordings: {eyesopen: {eeg: sub-01/absent.vhdr}}
        paramters: {}
    """)
    assert main(["check-manifest", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"neuroadapt check-manifest: error: {bad}: 2 problems in the manifest:")
    assert "Traceback" not in err
    assert str(dataset / "sub-01" / "absent.vhdr") in err and "did you mean 'parameters'?" in err

    good = write_manifest(tmp_path, """
        dataset: {root: rec}
        participants:
          - id: "01"
            recordings: {eyesopen: {eeg: sub-01/eo.vhdr}}
    """, name="good.yaml")
    assert main(["check-manifest", str(good)]) == 0
    out = capsys.readouterr().out
    assert "Participants:  1 (1 included, 0 excluded)" in out and "1 EEG, 0 robot logs" in out


def test_readme_example_manifest_is_valid(tmp_path):
    """The manifest shown in README.md loads once its files exist."""
    readme = (PROJECT_ROOT / "README.md").read_text()
    example = readme[readme.index("## Your own recordings"):].split("```yaml\n", 1)[1].split("```", 1)[0]
    example = example.replace("/data/my-study", str(tmp_path / "my-study"))
    touch(tmp_path / "my-study", *re.findall(r"(?:eeg|robot): ([^,}]+)", example), "phenotype/questionnaire.tsv")
    manifest = load_manifest(write_manifest(tmp_path, example))
    assert [p.id for p in manifest.participants] == ["01", "02"]
    assert manifest.participants[1].exclude == "electrode cap slipped"
    assert manifest.participants[1].missing_roles == ("eyesclosed", "closedloop")
    assert manifest.parameters.bandpass.l_freq == 1.0


def test_optional_parameter_may_be_switched_off(tmp_path, dataset):
    path = write_manifest(tmp_path, """
        dataset: {root: rec}
        participants:
          - id: "01"
            recordings: {eyesopen: {eeg: sub-01/eo.vhdr}}
        parameters:
          asr: {line_freq_hz: null}
    """)
    assert load_manifest(path).parameters.asr.line_freq_hz is None
    path = write_manifest(tmp_path, """
        dataset: {root: rec}
        participants:
          - id: "01"
            recordings: {eyesopen: {eeg: sub-01/eo.vhdr}}
        parameters:
          asr: {line_freq_hz: 60}
    """)
    assert load_manifest(path).parameters.asr.line_freq_hz == 60.0


def test_derivatives_outside_the_root_only_from_the_command_line(tmp_path, dataset, monkeypatch, capsys):
    path = write_manifest(tmp_path, """
        dataset: {root: rec, derivatives: ../out}
        participants:
          - id: "01"
            recordings: {eyesopen: {eeg: sub-01/eo.vhdr}}
    """)
    problem = problem_at(problems_of(path), "dataset.derivatives")
    assert "(line 2)" in problem and "outside the dataset root" in problem and "--derivatives DIR" in problem
    monkeypatch.chdir(tmp_path)
    manifest = load_manifest(path, derivatives="elsewhere/out")  # relative to the current folder
    assert manifest.derivatives == tmp_path / "elsewhere" / "out"
    assert main(["check-manifest", str(path), "--derivatives", "elsewhere/out"]) == 0
    assert f"Derivatives:   {tmp_path / 'elsewhere' / 'out'}" in capsys.readouterr().out
    with pytest.raises(ManifestError) as info:
        load_manifest(path, derivatives="/usr/share/out")
    assert info.value.problems == ("--derivatives: outputs would be written into a system location: /usr/share/out",)


def test_system_locations():
    from pipeline.config.check import system_location

    for folder in ("/", "/etc", "/etc/x", "/usr/local/out", "/home", str(Path.home()), "/proc/1"):
        assert system_location(Path(folder)), folder
    for folder in ("/tmp/out", str(Path.home() / "study" / "derivatives"), "/data/study", "/var/tmp/x"):
        assert not system_location(Path(folder)), folder


def test_parameter_defaults_satisfy_their_own_declarations():
    """Every Literal default is one of its choices, every bounded default inside its bounds, and the
    study's values break no relation: the declarations cannot refuse the study itself."""
    import dataclasses
    import typing

    from pipeline.config.parameter_check import _within
    from pipeline.config.semantics import parameter_problems
    from pipeline.config.parameters import Parameters

    def check(value, hint, where):
        origin, args = typing.get_origin(hint), typing.get_args(hint)
        if origin is typing.Annotated:
            assert all(_within(value, bound) for bound in hint.__metadata__), where
            check(value, args[0], where)
        elif origin is typing.Literal:
            assert value in args, where
        elif origin is tuple:
            for item, arg in zip(value, args):
                check(item, arg, where)

    defaults, n_declared = Parameters(), 0
    for section in dataclasses.fields(Parameters):
        value = getattr(defaults, section.name)
        if dataclasses.is_dataclass(value):
            hints = typing.get_type_hints(type(value), include_extras=True)
            for name, hint in hints.items():
                n_declared += typing.get_origin(hint) in (typing.Annotated, typing.Literal)
                check(getattr(value, name), hint, f"{section.name}.{name}")
    assert n_declared >= 20
    assert parameter_problems(defaults, {}) == []


def test_relations_are_not_judged_on_a_refused_value(tmp_path, dataset):
    """h_freq: .inf is one problem, not also 'l_freq must be below h_freq' against the default."""
    path = write_manifest(tmp_path, """
        dataset: {root: rec}
        participants:
          - id: "01"
            recordings: {eyesopen: {eeg: sub-01/eo.vhdr}}
        parameters:
          bandpass: {h_freq: .inf, l_freq: 60}
    """)
    assert problems_of(path) == ["parameters.bandpass.h_freq (line 7): must be a finite number, not inf"]
