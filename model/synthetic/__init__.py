"""The synthetic corpus, the embedded default: a text grammar (`text`), a gesture lexicon with a
scheduler and two-link arms (`gestures`, also the engine of the manual method) and the corpus
writer in the TED format (`corpus`). The language and lexicon live in `lexicon.toml`."""
