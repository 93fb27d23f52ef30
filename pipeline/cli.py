"""The ``neuroadapt`` command line.

Each subcommand is a thin shell around a function of the package: it parses
arguments, calls that function and prints its result. A problem with an input
(:class:`~pipeline.errors.InputError`) is printed as one line and exits with
status 2; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence

from pipeline import __version__
from pipeline.errors import InputError

logger = logging.getLogger("neuroadapt")

_COMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]]] = {}


def command(name: str, help_text: str, arguments: Callable[[argparse.ArgumentParser], None]):
    """Register ``func`` as the subcommand ``name`` (decorator)."""

    def register(func: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
        _COMMANDS[name] = (help_text, arguments, func)
        return func

    return register


def _inspect_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="an EEG recording (BrainVision, EDF, BDF, EEGLAB, FIF, XDF) or a robot log (.mcap)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")


@command("inspect", "describe an EEG recording or robot log", _inspect_arguments)
def _inspect(args: argparse.Namespace) -> int:
    import json

    from pipeline.io.inspect import format_summary, inspect_file

    summary = inspect_file(args.file)
    print(json.dumps(summary, indent=2) if args.json else format_summary(summary))
    return 0


def _check_manifest_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("manifest", nargs="?", default="data_manifest.yaml", help="the manifest (default: %(default)s)")


@command("check-manifest", "validate a data manifest and say what it will process", _check_manifest_arguments)
def _check_manifest(args: argparse.Namespace) -> int:
    from pipeline.manifest import describe_manifest, load_manifest

    print(describe_manifest(load_manifest(args.manifest)))
    return 0


def _run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--manifest", default="data_manifest.yaml", help="the manifest (default: %(default)s)")
    parser.add_argument("--cores", type=int, default=2, help="cores Snakemake may use (default: %(default)s)")
    parser.add_argument("snakemake_args", nargs=argparse.REMAINDER, help="further arguments, passed to Snakemake as they are")


@command("run", "run the whole workflow (the Snakefile) on a manifest", _run_arguments)
def _run(args: argparse.Namespace) -> int:
    """Exit status: Snakemake's; 1 when a recording failed (the report lists it); 128 + the signal's
    number when SIGINT or SIGTERM stopped the run (Snakemake stopped first)."""
    from pipeline.workflow import Interrupted, run_workflow

    try:
        return run_workflow(args.manifest, cores=args.cores, extra=args.snakemake_args)
    except Interrupted as stop:
        print(f"neuroadapt run: {stop}", file=sys.stderr)
        return 128 + stop.signum


def _clean_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="an EEG recording in any readable format")
    parser.add_argument("--out", required=True, help="folder for the cleaned FIF, the ICA and the QC record")
    parser.add_argument("--manifest", default=None, help="take the parameters from this manifest (default: the study's)")


@command("clean", "run the cleaning chain on one recording", _clean_arguments)
def _clean(args: argparse.Namespace) -> int:
    from pipeline.preprocess.chain import clean_file

    outputs = clean_file(args.file, args.out, manifest=args.manifest)
    for path in outputs.values():
        print(path)
    return 0


def _simulate_arguments(parser: argparse.ArgumentParser) -> None:
    from pipeline.simulate.presets import PRESETS

    parser.add_argument("--preset", choices=tuple(PRESETS), default="quick", help="dataset size (default: %(default)s)")
    parser.add_argument("--out", required=True, help="folder for the BIDS dataset")
    parser.add_argument("--seed", type=int, default=42, help="random seed (default: %(default)s)")
    parser.add_argument("--jobs", type=int, default=1, metavar="N",
                        help="participants simulated at once, one process each; -1 uses every CPU; the dataset "
                             "is the same for any N (default: %(default)s)")


@command("simulate", "generate a whole simulated BIDS dataset and its manifest", _simulate_arguments)
def _simulate(args: argparse.Namespace) -> int:
    from pipeline.simulate.dataset import simulate_dataset

    manifest = simulate_dataset(args.preset, args.out, seed=args.seed, n_jobs=args.jobs)
    print(manifest)
    return 0


def _plot_trial_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, help="the figure to write (.png or .pdf)")
    parser.add_argument("--sigma-0", type=float, default=0.25, help="σ̄0, where motion stops (default: %(default)s)")
    parser.add_argument("--sigma-1", type=float, default=0.40, help="σ̄1, where damping starts (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the operator (default: %(default)s)")


@command("plot-trial", "draw one simulated trial: q3, σ, damping, hand force, prediction error", _plot_trial_arguments)
def _plot_trial(args: argparse.Namespace) -> int:
    from pipeline.simulate.trial_figure import plot_trial

    print(plot_trial(args.out, sigma_0=args.sigma_0, sigma_1=args.sigma_1, seed=args.seed))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="neuroadapt",
        description="Reproduce 'Neuroadaptation in Physical Human-Robot Collaboration': the EEG pipeline and "
                    "statistics (a Snakemake workflow over a data manifest) and the closed-loop simulator.")
    parser.add_argument("--version", action="version", version=f"neuroadapt {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress at INFO level")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (help_text, arguments, func) in _COMMANDS.items():
        sub_parser = sub.add_parser(name, help=help_text, description=help_text)
        arguments(sub_parser)
        sub_parser.set_defaults(func=func)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``neuroadapt`` console script."""
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # only `run` takes arguments it does not know: they are Snakemake's (e.g. `run -n`)
        if not hasattr(args, "snakemake_args"):
            parser.error(f"unrecognized arguments: {' '.join(unknown)}")
        args.snakemake_args = unknown + args.snakemake_args
    logging.basicConfig(level=logging.DEBUG if args.debug else logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except InputError as err:
        if args.debug:
            raise
        print(f"neuroadapt {args.command}: error: {err}", file=sys.stderr)
        return InputError.exit_status


if __name__ == "__main__":
    sys.exit(main())
