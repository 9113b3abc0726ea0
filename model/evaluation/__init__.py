"""Objective evaluation of gesture motion: the metrics (`metrics`), the synthetic corpus's
semantic check (`semantic`) and the harness that runs methods on the test split (`harness`)."""
