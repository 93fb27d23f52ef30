"""``neuroadapt online``: the study's closed loop as live processes talking Lab Streaming Layer.

One process per concept, each in its own module: the simulated robot and the
simulated EEG (or a replay of a recording) as LSL sources
(:mod:`.sources`), the loop that cuts, filters and classifies each epoch and
runs the agent (:mod:`.loop`, with its ring buffer in :mod:`.buffer`), and
the session that starts them, records every stream like a lab recorder and
writes the dataset and the latency table (:mod:`.session`,
:mod:`.latency`). LSL stays on loopback (:mod:`.lsl`).
"""
