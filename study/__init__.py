"""Study configuration, stimulus sets, counterbalancing, questionnaire, crowd batches and results,
simulated participants, and the `gesture-study` command line."""
