"""Studies and tools on top of the simulation: parameter sweeps on the Dask engine
(:mod:`.sweep`, :mod:`.engine`) with one writer per output file (:mod:`.filelock`), the
kernel speed benchmark (:mod:`.bench`), brute-force numpy references for the contact
geometry (:mod:`.reference`) and the regenerated blocks of the Markdown docs
(:mod:`.docs_blocks`)."""
