"""The study: the study file and its shared definitions, the one stimulus path (`stimuli`) and
stimulus sets, the plan of a crowd batch (one type, one reader: `plan`), counterbalancing, the
batch and its folder, ingestion, exclusions, top-up, simulated participants and the lab pilot; and
the two seams, `designs` (one module per study design: the paper's Likert design first) and
`platforms` (one module per crowd platform: MTurk first). The command line is `cli`'s."""
