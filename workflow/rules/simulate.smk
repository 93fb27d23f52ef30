# Generate the bundled simulated dataset when the manifest has a `simulate:` block.
# The DeepConvNet is trained first on a simulated "earlier study" and cached beside
# the dataset; the dataset's outputs are every input file the manifest lists, with
# each recording's companion files (so the workflow simulates exactly when one is
# missing, and the imports' inputs are the same before and after), and the dataset's and the
# ground-truth folder's descriptions (`SIMULATED`). Every other job reads one of these, so none
# writes into the dataset's folder before the simulator has written it whole (it must find the
# folder empty). The simulation's log and benchmark record stay outside the dataset.

if MANIFEST.simulate is not None:
    from pipeline.simulate.presets import conflict_net_path

    CONFLICT_NET = str(conflict_net_path(MANIFEST.root, MANIFEST.simulate.preset, MANIFEST.simulate.seed))

    rule train_conflict_net:
        output:
            net=CONFLICT_NET,
        params:
            preset=MANIFEST.simulate.preset,
            seed=MANIFEST.simulate.seed,
        threads: MAX_THREADS
        log:
            str(Path(CONFLICT_NET).parent / "logs" / "train_conflict_net.log")
        benchmark:
            str(Path(CONFLICT_NET).parent / "benchmarks" / "train_conflict_net.tsv")
        run:
            with job_log(log[0]):
                from pipeline.simulate.dataset import train_or_load_conflict_net
                from pipeline.simulate.presets import PRESETS

                train_or_load_conflict_net(output.net, PRESETS[params.preset], params.seed)

    rule simulate:
        input:
            net=CONFLICT_NET,
        output:
            list(dict.fromkeys([*(str(path) for path in MANIFEST.input_files()),
                                *(path for files in EEG_FILES.values() for path in files)])),
            descriptions=SIMULATED,
        params:
            preset=MANIFEST.simulate.preset,
            seed=MANIFEST.simulate.seed,
        threads: MAX_THREADS
        log:
            str(Path(CONFLICT_NET).parent / "logs" / "simulate.log")
        benchmark:
            str(Path(CONFLICT_NET).parent / "benchmarks" / "simulate.tsv")
        run:
            with job_log(log[0]):
                from pipeline.simulate.dataset import simulate_dataset

                simulate_dataset(params.preset, MANIFEST.root, seed=params.seed, conflict_net=input.net,
                                 n_jobs=threads)
