# Generate the bundled simulated dataset when the manifest has a `simulate:` block.
# Its outputs are every input file the manifest lists (so the workflow simulates
# exactly when one is missing) and the ground-truth folder's description.

if MANIFEST.simulate is not None:

    rule simulate:
        output:
            [str(path) for path in MANIFEST.input_files()],
            truth=str(MANIFEST.root / "derivatives" / "simulation" / "dataset_description.json"),
        params:
            preset=MANIFEST.simulate.preset,
            seed=MANIFEST.simulate.seed,
        threads: workflow.cores
        run:
            from pipeline.simulate.dataset import simulate_dataset

            simulate_dataset(params.preset, MANIFEST.root, seed=params.seed)
