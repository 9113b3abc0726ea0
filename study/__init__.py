"""The study side of the toolkit: the `gesture-study` command line (`cli`), the demo (`demo`) and
the one stimulus path (`stimuli`: a sentence spoken and gestured by a method, or every method
side by side). The study file, counterbalancing, crowd batches and their results join here."""
